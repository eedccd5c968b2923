// Glass catalogue and n(λ): the makers' published nd / Vd (data sheets, not our output), the
// catalogue builder's independent nd (Python, make_catalog.py) for every row, the nd/Vd
// model's defining properties, name lookup and every parser error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/error.h"
#include "optics/glass.h"

namespace lr {
namespace {

const GlassCatalogue& catalogue() {
  static const GlassCatalogue c = GlassCatalogue::load("lenses/glass/catalog.tsv");
  return c;
}

std::string parse_error(const std::string& text) {
  try {
    GlassCatalogue::parse(text, "g.tsv");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

const char* const kHeader = "maker\tglass\tformula\tcoefficients\twl_min_um\twl_max_um\tnd_calc\tvd_calc\tnd_db\tvd_db\tsource_path\n";

struct Published {
  const char* maker;
  const char* name;
  double nd, vd;
};
// Catalogue (data sheet) values, 5 decimals for nd and 2 for Vd.
const Published kPublished[] = {
    {"SCHOTT", "N-BK7", 1.51680, 64.17}, {"SCHOTT", "N-SF11", 1.78472, 25.68}, {"SCHOTT", "F2", 1.62004, 36.37},
    {"SCHOTT", "SF6", 1.80518, 25.43},   {"SCHOTT", "N-SF6", 1.80518, 25.36},  {"OHARA", "S-LAH79", 2.00330, 28.27},
    {"HOYA", "E-FD1", 1.71736, 29.50},   {"CDGM", "H-K9L", 1.51680, 64.20},
};

TEST(Glass, CatalogueGlassesMatchPublishedNdAndVdAtTheDFAndCLines) {
  for (const Published& p : kPublished) {
    SCOPED_TRACE(std::string(p.maker) + " " + p.name);
    const CatalogueGlass* g = catalogue().find(p.maker, p.name);
    ASSERT_NE(g, nullptr);
    const double nd = catalogue_glass_index(*g, kWavelengthD_nm);
    const double nf = catalogue_glass_index(*g, kWavelengthF_nm);
    const double nc = catalogue_glass_index(*g, kWavelengthC_nm);
    EXPECT_NEAR(nd, p.nd, 1e-5);
    // Vd rounded to 0.005 moves (nd - 1) / Vd by at most 6e-6 for these glasses.
    EXPECT_NEAR(nf - nc, (p.nd - 1) / p.vd, 1e-5);
  }
}

TEST(Glass, SchottDataSheetIndicesAtTheFAndCLines) {
  // SCHOTT data sheets: nF (486.1 nm) and nC (656.3 nm), 5 decimals.
  struct Line {
    const char* name;
    double nf, nc;
  };
  for (const Line& l : {Line{"N-BK7", 1.52238, 1.51432}, Line{"F2", 1.63208, 1.61503}, Line{"SF6", 1.82775, 1.79609}}) {
    SCOPED_TRACE(l.name);
    const CatalogueGlass* g = catalogue().find("SCHOTT", l.name);
    ASSERT_NE(g, nullptr);
    EXPECT_NEAR(catalogue_glass_index(*g, kWavelengthF_nm), l.nf, 1e-5);
    EXPECT_NEAR(catalogue_glass_index(*g, kWavelengthC_nm), l.nc, 1e-5);
  }
}

TEST(Glass, EveryRowMatchesTheBuildersNdAndIsNormalDispersionOver380To780) {
  // nd_calc (6 decimals) was computed by make_catalog.py from the same coefficients: an
  // independent evaluation of both formulas and all five exponent patterns of formula 3.
  ASSERT_EQ(catalogue().glasses().size(), 1610u);
  int formula2 = 0, formula3 = 0;
  for (const CatalogueGlass& g : catalogue().glasses()) {
    SCOPED_TRACE(g.label());
    (g.formula == 2 ? formula2 : formula3)++;
    double nd_calc = 0;
    {
      // Column 7 of the row: read back through the file, not through the parser.
      static const std::vector<std::string> lines = [] {
        std::vector<std::string> out;
        FILE* f = std::fopen("lenses/glass/catalog.tsv", "rb");
        char buf[4096];
        while (f && std::fgets(buf, sizeof buf, f)) out.emplace_back(buf);
        if (f) std::fclose(f);
        return out;
      }();
      const std::string& line = lines[size_t(g.source_line - 1)];
      size_t pos = 0;
      for (int tab = 0; tab < 6; ++tab) pos = line.find('\t', pos) + 1;
      nd_calc = std::stod(line.substr(pos));
    }
    EXPECT_NEAR(catalogue_glass_index(g, kWavelengthD_nm), nd_calc, 5.1e-7);
    double previous = INFINITY;
    for (int nm = 380; nm <= 780; ++nm) {
      const double n = catalogue_glass_index(g, nm);
      ASSERT_TRUE(std::isfinite(n) && n > 1 && n < previous) << nm << " nm";
      previous = n;
    }
  }
  EXPECT_EQ(formula2, 638);
  EXPECT_EQ(formula3, 972);
}

TEST(Glass, ConstantMediumIsTheGivenIndexAtEveryWavelengthBitForBit) {
  const Medium m = Medium::constant(1.67);
  EXPECT_FALSE(m.dispersive());
  EXPECT_FALSE(m.abbe_number());
  for (double nm : {380.0, kWavelengthD_nm, 587.6, 700.0}) EXPECT_EQ(m.index_at(nm), 1.67);
  EXPECT_EQ(Medium().index_at(500), 1.0);
}

TEST(Glass, AbbeModelReproducesNdExactlyAndTheDispersionOfVd) {
  for (const Published& p : kPublished) {
    SCOPED_TRACE(p.name);
    const Medium m = Medium::from_abbe(p.nd, p.vd, {});
    EXPECT_TRUE(m.dispersive());
    EXPECT_EQ(m.nd(), p.nd);
    EXPECT_EQ(m.index_at(kWavelengthD_nm), p.nd);  // bit for bit
    const double nf = m.index_at(kWavelengthF_nm), nc = m.index_at(kWavelengthC_nm), ng = m.index_at(kWavelengthG_nm);
    EXPECT_NEAR(nf - nc, (p.nd - 1) / p.vd, 1e-14);
    EXPECT_NEAR((ng - nf) / (nf - nc), 0.6438 - 0.001682 * p.vd, 1e-10);
    EXPECT_EQ(*m.abbe_number(), p.vd);
  }
}

TEST(Glass, AbbeModelFollowsRealNormalGlassesAcrossTheVisible) {
  // The model from nominal nd / Vd against the maker's formula: the normal-line partial
  // dispersion keeps it within a few 1e-4 from 400 to 700 nm (dense flints deviate most, near 400 nm).
  struct Case {
    const char* name;
    double tolerance;
  };
  for (const Case& c : {Case{"N-BK7", 2e-4}, Case{"F2", 2e-4}, Case{"N-LAK9", 3e-4}, Case{"SF6", 1.5e-3}}) {
    SCOPED_TRACE(c.name);
    const CatalogueGlass& g = *catalogue().find("SCHOTT", c.name);
    const Medium m = Medium::from_abbe(*g.nominal_nd, *g.nominal_vd, {});
    for (int nm = 400; nm <= 700; nm += 5) EXPECT_NEAR(m.index_at(nm), catalogue_glass_index(g, nm), c.tolerance) << nm;
  }
}

TEST(Glass, CatalogueMediumUsesTheFormula) {
  const CatalogueGlass& g = *catalogue().find("SCHOTT", "N-BK7");
  const Medium m = Medium::from_glass(g, {});
  EXPECT_EQ(m.glass_label(), "SCHOTT N-BK7");
  EXPECT_EQ(m.nd(), catalogue_glass_index(g, kWavelengthD_nm));
  EXPECT_EQ(m.index_at(450), catalogue_glass_index(g, 450));
  EXPECT_NEAR(*m.abbe_number(), 64.17, 0.005);
  EXPECT_FALSE(m == Medium::from_abbe(1.5168, 64.17, {}));
  EXPECT_TRUE(m == Medium::from_glass(g, {}));
}

TEST(Glass, RejectsBadAbbeData) {
  EXPECT_THROW(Medium::from_abbe(1.5, 0, {"a.dat", 3, 4}), InputError);
  EXPECT_THROW(Medium::from_abbe(1.0, 60, {"a.dat", 3, 4}), InputError);
}

TEST(Glass, LooksUpNamesInMakerOrderIgnoringCase) {
  const std::vector<std::string> cdgm_first = {"CDGM", "SCHOTT"};
  const CatalogueGlass& f2_cdgm = catalogue().lookup("F2", cdgm_first, {});
  EXPECT_EQ(f2_cdgm.maker, "CDGM");
  EXPECT_NEAR(catalogue_glass_index(f2_cdgm, kWavelengthD_nm), 1.61293, 1e-5);
  EXPECT_EQ(catalogue().lookup("F2", {}, {}).maker, "SCHOTT");  // catalogue order: SCHOTT first
  EXPECT_EQ(catalogue().lookup("n-bk7", {}, {}).name, "N-BK7");
  const std::vector<std::string> lower_case_maker = {"schott"};
  EXPECT_EQ(catalogue().lookup("SF6", lower_case_maker, {}).maker, "SCHOTT");
}

TEST(Glass, UnknownNameNamesFileLineAndTheClosestGlasses) {
  const std::vector<std::string> schott = {"SCHOTT"};
  try {
    catalogue().lookup("N-BK8", schott, {"lens.zmx", 12, 6});
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("lens.zmx:12:6: unknown glass 'N-BK8' (not among the SCHOTT glasses of lenses/glass/catalog.tsv)", 0), 0u)
        << m;
    EXPECT_NE(m.find("closest: SCHOTT N-BK7"), std::string::npos) << m;
  }
  // Obsolete SCHOTT names are absent; the suggestions show the current ones.
  const std::vector<std::string> closest = catalogue().closest_names("BK7", schott, 5);
  ASSERT_EQ(closest.size(), 5u);
  EXPECT_NE(std::find(closest.begin(), closest.end(), "SCHOTT N-BK7"), closest.end());
}

TEST(Glass, ParsesAMinimalTable) {
  const GlassCatalogue c = GlassCatalogue::parse(
      std::string(kHeader) +
          "SCHOTT\tN-BK7\t2\t0 1.03961212 0.00600069867 0.231792344 0.0200179144 1.01046945 103.560653\t0.3\t2.5\t"
          "1.516800\t64.1673\t1.5168\t64.17\tx.yml\r\n"
          "HOYA\tFC5\t3\t2.1 -0.01 2 0.01 -2\t0.4\t0.7\t1.5\t70\t\t\tx.yml",
      "g.tsv");
  ASSERT_EQ(c.glasses().size(), 2u);
  EXPECT_EQ(c.glasses()[1].coefficients.size(), 5u);
  EXPECT_FALSE(c.glasses()[1].nominal_nd);
  EXPECT_EQ(*c.glasses()[0].nominal_vd, 64.17);
  EXPECT_EQ(c.glasses()[1].source_line, 3);
  const double um = 0.5;  // n^2 = 2.1 - 0.01 um^2 + 0.01 / um^2
  EXPECT_NEAR(catalogue_glass_index(c.glasses()[1], 500), std::sqrt(2.1 - 0.01 * um * um + 0.01 / (um * um)), 1e-15);
  EXPECT_EQ(c.makers(), (std::vector<std::string>{"SCHOTT", "HOYA"}));
}

TEST(Glass, RejectsMalformedTables) {
  const std::string row_tail = "\t0.3\t2.5\t1.5\t60\t\t\tx.yml\n";
  EXPECT_EQ(parse_error(""), "g.tsv: empty glass catalogue (no header line)");
  EXPECT_EQ(parse_error("maker\tglas\n"), "g.tsv:1:7: expected the header column 'glass'");
  EXPECT_EQ(parse_error(std::string(kHeader) + "SCHOTT\tX\t2\n"), "g.tsv:2: expected 11 tab-separated columns, found 3");
  EXPECT_EQ(parse_error(std::string(kHeader) + "SCHOTT\tX\t5\t0 1 2" + row_tail),
            "g.tsv:2:10: dispersion formula 5 is not supported (2: Sellmeier-2, 3: polynomial)");
  EXPECT_EQ(parse_error(std::string(kHeader) + "SCHOTT\tX\t2\t0 1" + row_tail),
            "g.tsv:2:12: expected C1 and pairs of coefficients (an odd number, at least 3), found 2");
  EXPECT_EQ(parse_error(std::string(kHeader) + "SCHOTT\tX\t2\t0 1 x" + row_tail),
            "g.tsv:2:16: expected a finite number for a coefficient, found 'x'");
  EXPECT_EQ(parse_error(std::string(kHeader) + "SCHOTT\tX\t2\t0 1 2\t0.9\t0.5\t1.5\t60\t\t\tx\n"),
            "g.tsv:2:18: the wavelength range must satisfy 0 < wl_min_um < wl_max_um, found 0.9 .. 0.5");
  EXPECT_EQ(parse_error(std::string(kHeader) + "SCHOTT\tX\t2\t0 1 2" + row_tail + "schott\tx\t2\t0 1 2" + row_tail),
            "g.tsv:3:1: schott x is listed twice (first on line 2)");
}

}  // namespace
}  // namespace lr
