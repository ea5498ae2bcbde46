// Appendix A's segment formulas against Table 4 (geometry) and Table 3 (values).
#include <cmath>

#include <gtest/gtest.h>

#include "bcg/error.hpp"
#include "bcg/model/geometry.hpp"

namespace {

using bcg::model::segment_elements;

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
    const auto e = segment_elements({row.l, row.r, row.h});
    EXPECT_NEAR(e.resistance, row.R, 1e-3 * row.R) << row.segment;
    EXPECT_NEAR(e.capacitance, row.C, 1e-3 * row.C) << row.segment;
    if (row.L > 0) {
      EXPECT_NEAR(e.inductance, row.L, 1e-3 * row.L) << row.segment;
    }
    EXPECT_DOUBLE_EQ(e.gamma, 1.56e-3 / e.capacitance) << row.segment;
  }
}

// What the docs say: the arch does not reproduce, nor do most gammas.
TEST(ModelGeometry, ArchAndGammasDoNotFollowTheFormulas) {
  const auto arch = segment_elements({5.9, 1.25, 0.139});
  EXPECT_GT(std::abs(arch.resistance - 2 * 0.00011683) / (2 * 0.00011683), 0.1);
  EXPECT_GT(std::abs(arch.capacitance - 0.12078980) / 0.12078980, 0.1);
  const auto ascending = segment_elements({4, 1.44, 0.158});
  EXPECT_GT(std::abs(ascending.gamma - 0.00713074) / 0.00713074, 0.1);
  // A closed form: doubling the length doubles R, L and C and halves gamma.
  const auto once = segment_elements({10, 0.5, 0.05}), twice = segment_elements({20, 0.5, 0.05});
  EXPECT_DOUBLE_EQ(twice.resistance, 2 * once.resistance);
  EXPECT_DOUBLE_EQ(twice.inductance, 2 * once.inductance);
  EXPECT_DOUBLE_EQ(twice.capacitance, 2 * once.capacitance);
  EXPECT_DOUBLE_EQ(twice.gamma, once.gamma / 2);
}

TEST(ModelGeometry, BadGeometryIsAnError) {
  EXPECT_THROW(segment_elements({0, 1, 0.1}), bcg::Error);
  EXPECT_THROW(segment_elements({1, -1, 0.1}), bcg::Error);
  EXPECT_THROW(segment_elements({1, 1, std::nan("")}), bcg::Error);
}

}  // namespace
