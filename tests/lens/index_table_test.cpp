// The batch tracer's per-ray index tables against the exact formulas (index_table.h states
// the bound: 2e-9 for the catalogue; tested below 1e-8).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "optics/glass.h"
#include "optics/index_table.h"

namespace lr {
namespace {

double max_table_error(const Medium& m) {
  const IndexTable table(m);
  double worst = 0;
  // An irregular step, so the samples fall everywhere within the 2 nm intervals.
  for (double nm = 380; nm <= 780; nm += 0.37) worst = std::max(worst, std::abs(table.at(nm) - m.index_at(nm)));
  return std::max(worst, std::abs(table.at(780) - m.index_at(780)));
}

TEST(IndexTable, EveryCatalogueGlassWithinOneInTenToTheEight) {
  const GlassCatalogue catalogue = GlassCatalogue::load("lenses/glass/catalog.tsv");
  double worst = 0;
  for (const CatalogueGlass& g : catalogue.glasses()) worst = std::max(worst, max_table_error(Medium::from_glass(g, {})));
  EXPECT_LT(worst, 1e-8);
}

TEST(IndexTable, AbbeModelAndConstantIndex) {
  EXPECT_LT(max_table_error(Medium::from_abbe(1.92286, 18.9, {})), 1e-9);
  EXPECT_LT(max_table_error(Medium::from_abbe(1.5168, 64.17, {})), 1e-9);
  const IndexTable constant(Medium::constant(1.67));
  EXPECT_NEAR(constant.at(500), 1.67, 1e-15);
}

TEST(IndexTable, BatchEvaluationEqualsTheScalarOneAndClampsTheRange) {
  const IndexTable table(Medium::from_abbe(1.7, 30, {}));
  double nm[64], n[64];
  for (int i = 0; i < 64; ++i) nm[i] = 370 + 6.5 * i;  // 370 .. 779.5: the first two clamp to 380
  IndexTable::Positions positions;
  IndexTable::locate(nm, 64, positions);
  table.evaluate(positions, n);
  for (int i = 0; i < 64; ++i) EXPECT_NEAR(n[i], table.at(nm[i]), 1e-15) << nm[i];
  EXPECT_EQ(table.at(370), table.at(380));
  EXPECT_EQ(table.at(800), table.at(780));
}

}  // namespace
}  // namespace lr
