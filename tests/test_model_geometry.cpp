// Appendix A's segment formulas against Table 4 (geometry) and Table 3 (values):
// what the README says of the paper's tables. The model's defaults are Table
// 3's values, so the formulas live here, as the check of those tables.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

namespace {

struct SegmentElements {
  double resistance = 0;   // mmHg s/ml (the whole segment: a + b halves)
  double inductance = 0;   // mmHg s^2/ml
  double capacitance = 0;  // ml/mmHg
  double gamma = 0;        // mmHg s/ml
};

// R = 8 pi l eta / S^2, L = rho_b l / S, C = 3 l S (a + 1)^2 / (E (2a + 1)),
// gamma = delta / C, with S = pi r^2 and a = r / h, and the constants of
// Appendix A (rho_b = 1.05 g/cm^3, eta = 0.035 g/(cm s), E = 4e6 dyne/cm^2,
// delta = 1.56e-3 s), converted from CGS with 1 mmHg = 1333.224 dyne/cm^2.
SegmentElements segment_elements(double length_cm, double radius_cm, double thickness_cm) {
  constexpr double dyne_cm2_per_mmHg = 1333.224, rho_b = 1.05, eta = 0.035, young = 4e6, delta = 1.56e-3;
  const double area = std::numbers::pi * radius_cm * radius_cm;
  const double a = radius_cm / thickness_cm;
  SegmentElements e;
  e.resistance = 8 * std::numbers::pi * length_cm * eta / (area * area) / dyne_cm2_per_mmHg;
  e.inductance = rho_b * length_cm / area / dyne_cm2_per_mmHg;
  e.capacitance = 3 * length_cm * area * (a + 1) * (a + 1) / (young * (2 * a + 1)) * dyne_cm2_per_mmHg;
  e.gamma = delta / e.capacitance;
  return e;
}

struct Row {
  const char* segment;
  double l, r, h;           // Table 4
  double R, L, C;           // Table 3 (R = Ra + Rb; L < 0: not in Table 3 for this segment)
};

// Table 3's L3 sits between the ascending aorta and the arch; L4..L6 and L14
// follow the thoracic, abdominal, iliac and carotid segments.
const Row rows[] = {
    {"ascending aorta", 4, 1.44, 0.158, 2 * 0.00003111, -1, 0.13853688},
    {"thoracic aorta", 15.6, 0.96, 0.117, 2 * 0.00061427, 0.00424581, 0.21968142},
    {"abdominal aorta", 15.9, 0.85, 0.105, 2 * 0.00101868, 0.00551999, 0.17355893},
    {"iliac arteries", 5.8, 0.52, 0.076, 2 * 0.00265297, 0.00538022, 0.02062154},
    {"carotid artery", 20.8, 0.39, 0.064, 2 * 0.03006924, 0.03430149, 0.03790125},
};

TEST(ModelGeometry, Table4ReproducesTable3) {
  for (const auto& row : rows) {
    const auto e = segment_elements(row.l, row.r, row.h);
    EXPECT_NEAR(e.resistance, row.R, 1e-3 * row.R) << row.segment;
    EXPECT_NEAR(e.capacitance, row.C, 1e-3 * row.C) << row.segment;
    if (row.L > 0) {
      EXPECT_NEAR(e.inductance, row.L, 1e-3 * row.L) << row.segment;
    }
  }
}

// What the docs say: the arch does not reproduce, nor do most gammas.
TEST(ModelGeometry, ArchAndGammasDoNotFollowTheFormulas) {
  const auto arch = segment_elements(5.9, 1.25, 0.139);
  EXPECT_GT(std::abs(arch.resistance - 2 * 0.00011683) / (2 * 0.00011683), 0.1);
  EXPECT_GT(std::abs(arch.capacitance - 0.12078980) / 0.12078980, 0.1);
  const auto ascending = segment_elements(4, 1.44, 0.158);
  EXPECT_GT(std::abs(ascending.gamma - 0.00713074) / 0.00713074, 0.1);
}

}  // namespace
