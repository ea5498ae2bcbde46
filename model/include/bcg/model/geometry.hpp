// R, L, C and gamma of an arterial segment from its geometry (Appendix A):
//
//   R = 8 pi l eta / S^2,  L = rho_b l / S,  C = 3 l S (a + 1)^2 / (E (2a + 1)),  gamma = delta / C
//
// with S = pi r^2 and a = r / h, converted to the paper's units (mmHg s/ml,
// mmHg s^2/ml, ml/mmHg, mmHg s/ml; 1 mmHg = 1333.224 dyne/cm^2).
//
//   auto e = bcg::model::segment_elements({.length_cm = 15.6, .radius_cm = 0.96, .thickness_cm = 0.117});
//   // e.resistance = R4a + R4b of Table 3, e.inductance = L4, e.capacitance = C4
//
// What we checked: Table 4's geometry reproduces Table 3 (to 0.1 %) for the
// ascending, thoracic, abdominal, iliac and carotid segments (R split into
// halves a and b), not for the aortic arch; Table 3's gamma values do not
// follow delta / C (except the carotid's). Table 3 implies 1 mmHg = 1332.5
// dyne/cm^2. The defaults of the model therefore stay Table 3's values.
#pragma once

namespace bcg::model {

struct SegmentGeometry {
  double length_cm = 0;     ///< l
  double radius_cm = 0;     ///< r
  double thickness_cm = 0;  ///< wall thickness h
};

/// The paper's constants (Appendix A).
struct WallConstants {
  double blood_density_g_cm3 = 1.05;      ///< rho_b
  double viscosity_g_cm_s = 0.035;        ///< eta
  double young_modulus_dyne_cm2 = 4e6;    ///< E
  double viscoelastic_delta_s = 1.56e-3;  ///< delta
};

struct SegmentElements {
  double resistance = 0;   ///< mmHg s/ml (the whole segment: a + b halves)
  double inductance = 0;   ///< mmHg s^2/ml
  double capacitance = 0;  ///< ml/mmHg
  double gamma = 0;        ///< mmHg s/ml
};

/// Throws bcg::Error naming the first non-positive or non-finite input.
SegmentElements segment_elements(const SegmentGeometry& geometry, const WallConstants& constants = {});

}  // namespace bcg::model
