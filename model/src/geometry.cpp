#include "bcg/model/geometry.hpp"

#include <cmath>
#include <numbers>
#include <string>

#include "bcg/error.hpp"

namespace bcg::model {

namespace {
constexpr double dyne_cm2_per_mmHg = 1333.224;

void require_positive(double v, const char* name) {
  if (!(std::isfinite(v) && v > 0)) fail_data(name, std::to_string(v), "a positive, finite value");
}
}  // namespace

SegmentElements segment_elements(const SegmentGeometry& g, const WallConstants& k) {
  require_positive(g.length_cm, "segment length_cm");
  require_positive(g.radius_cm, "segment radius_cm");
  require_positive(g.thickness_cm, "segment thickness_cm");
  require_positive(k.blood_density_g_cm3, "blood density");
  require_positive(k.viscosity_g_cm_s, "blood viscosity");
  require_positive(k.young_modulus_dyne_cm2, "Young modulus");
  if (!(std::isfinite(k.viscoelastic_delta_s) && k.viscoelastic_delta_s >= 0))
    fail_data("viscoelastic delta", std::to_string(k.viscoelastic_delta_s), "a non-negative, finite value");
  const double area = std::numbers::pi * g.radius_cm * g.radius_cm;
  const double a = g.radius_cm / g.thickness_cm;
  SegmentElements e;
  // CGS (dyne s/cm^5, dyne s^2/cm^5, cm^5/dyne), then mmHg-based units.
  e.resistance = 8 * std::numbers::pi * g.length_cm * k.viscosity_g_cm_s / (area * area) / dyne_cm2_per_mmHg;
  e.inductance = k.blood_density_g_cm3 * g.length_cm / area / dyne_cm2_per_mmHg;
  e.capacitance = 3 * g.length_cm * area * (a + 1) * (a + 1) / (k.young_modulus_dyne_cm2 * (2 * a + 1)) * dyne_cm2_per_mmHg;
  e.gamma = k.viscoelastic_delta_s / e.capacitance;
  return e;
}

}  // namespace bcg::model
