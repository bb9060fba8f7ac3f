#include "partface/measure/measurements.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <functional>
#include <set>

#include "partface/base/error.hpp"

namespace partface::measure {
namespace {

const char* kFarkas = "Farkas 1994, adult norms (mean +- 3 SD, both sexes)";
const char* kZhuang = "Zhuang et al. 2010, US adults (mean +- 3 SD, both sexes)";
const char* kMethod = "lib/README.md §6";
const char* kDerived = "ratio of the norm ranges of its distances";

// Landmark positions by name for one face.
struct Points {
  const mesh::Vertices& V;
  const Landmarks& lm;
  const Eigen::MatrixX3d* offsets = nullptr;  // #landmarks by 3, or none
  Eigen::Vector3d operator()(const std::string& n) const {
    if (!offsets) return lm.position(V, n);
    const auto i = static_cast<Eigen::Index>(&lm.at(n) - lm.items.data());
    return lm.position(V, n) + offsets->row(i).transpose();
  }
  double d(const std::string& a, const std::string& b) const { return ((*this)(a) - (*this)(b)).norm(); }
  // Bilateral distance a-b: mean of the right and left sides ("en-ex" = mean(en_r-ex_r, en_l-ex_l)).
  double bi(const std::string& a, const std::string& b) const {
    auto side = [](const std::string& x, const char* s) {
      return (x == "n" || x == "prn" || x == "sn" || x == "sto" || x == "gn" || x == "tr") ? x : x + s;
    };
    return 0.5 * (d(side(a, "_r"), side(b, "_r")) + d(side(a, "_l"), side(b, "_l")));
  }
  // Left-right pair distance ("al-al").
  double pair(const std::string& a) const { return d(a + "_r", a + "_l"); }
};

// A definition as the table below gives it (MeasurementDef without the home parts, which home_table() adds).
struct Def {
  std::string abbr, name, definition;
  Unit unit;
  std::string part;
  bool paper_rejected;
  double norm_min, norm_max;
  std::string norm_source;
};

struct Entry {
  Def def;
  std::function<double(const Points&)> value;
  std::vector<std::string> landmarks;
};

const std::vector<Entry>& entries() {
  using U = Unit;
  static const std::vector<Entry> e = {
      {{"NWRW", "nasal width / root width", "al-al / mf-mf", U::ratio, "nose", false, 1.2, 2.4, kDerived},
       [](const Points& p) { return p.pair("al") / p.pair("mf"); },
       {"al_r", "al_l", "mf_r", "mf_l"}},
      {{"NWLB", "nasal width / length of bridge", "al-al / n-prn", U::ratio, "nose", false, 0.5, 1.0,
        kDerived},
       [](const Points& p) { return p.pair("al") / p.d("n", "prn"); },
       {"al_r", "al_l", "n", "prn"}},
      {{"NWWN", "nasal width / width of nostril", "al-al / sbal-sn", U::ratio, "nose", false, 1.8, 4.0,
        kDerived},
       [](const Points& p) { return p.pair("al") / p.bi("sbal", "sn"); },
       {"al_r", "al_l", "sbal_r", "sbal_l", "sn"}},
      {{"NRTP", "root width / tip protrusion", "mf-mf / sn-prn", U::ratio, "nose", false, 0.6, 1.6, kDerived},
       [](const Points& p) { return p.pair("mf") / p.d("sn", "prn"); },
       {"mf_r", "mf_l", "sn", "prn"}},
      {{"NBTP", "length of bridge / tip protrusion", "n-prn / sn-prn", U::ratio, "nose", false, 1.7, 3.4,
        kDerived},
       [](const Points& p) { return p.d("n", "prn") / p.d("sn", "prn"); },
       {"n", "prn", "sn"}},
      {{"NWTP", "nasal width / tip protrusion", "al-al / sn-prn", U::ratio, "nose", false, 1.2, 2.6,
        kDerived},
       [](const Points& p) { return p.pair("al") / p.d("sn", "prn"); },
       {"al_r", "al_l", "sn", "prn"}},
      {{"NRLB", "root width / length of bridge", "mf-mf / n-prn", U::ratio, "nose", false, 0.3, 0.6,
        kDerived},
       [](const Points& p) { return p.pair("mf") / p.d("n", "prn"); },
       {"mf_r", "mf_l", "n", "prn"}},
      {{"NRWN", "root width / width of nostril", "mf-mf / sbal-sn", U::ratio, "nose", false, 1.0, 2.6,
        kDerived},
       [](const Points& p) { return p.pair("mf") / p.bi("sbal", "sn"); },
       {"mf_r", "mf_l", "sbal_r", "sbal_l", "sn"}},
      {{"NBWN", "length of bridge / width of nostril", "n-prn / sbal-sn", U::ratio, "nose", false, 2.6, 5.6,
        kDerived},
       [](const Points& p) { return p.d("n", "prn") / p.bi("sbal", "sn"); },
       {"n", "prn", "sbal_r", "sbal_l", "sn"}},
      {{"WNTP", "width of nose / tip protrusion", "ac-ac / sn-prn", U::ratio, "nose", false, 1.0, 2.4,
        kDerived},
       [](const Points& p) { return p.pair("ac") / p.d("sn", "prn"); },
       {"ac_r", "ac_l", "sn", "prn"}},
      {{"PW", "philtrum width", "cph-cph", U::mm, "mouth", false, 7.0, 18.0, kFarkas},
       [](const Points& p) { return p.pair("cph"); },
       {"cph_r", "cph_l"}},
      {{"FH", "face height", "n-gn", U::mm, "mask", false, 95.0, 140.0, kFarkas},
       [](const Points& p) { return p.d("n", "gn"); },
       {"n", "gn"}},
      {{"OIW", "orbits interocular width", "en-en", U::mm, "eyes", false, 28.0, 40.0, kMethod},
       [](const Points& p) { return p.pair("en"); },
       {"en_r", "en_l"}},
      {{"OFL", "orbits fissure length", "en-ex", U::mm, "eyes", false, 24.0, 38.0, kFarkas},
       [](const Points& p) { return p.bi("en", "ex"); },
       {"en_r", "en_l", "ex_r", "ex_l"}},
      {{"OBW", "orbits biocular width", "ex-ex", U::mm, "eyes", false, 80.0, 100.0, kMethod},
       [](const Points& p) { return p.pair("ex"); },
       {"ex_r", "ex_l"}},
      {{"NH", "nose height", "n-sn", U::mm, "nose", false, 42.0, 65.0, kFarkas},
       [](const Points& p) { return p.d("n", "sn"); },
       {"n", "sn"}},
      {{"FW", "face width (lower face)", "jaw contour points at stomion height", U::mm, "mask", false, 95.0,
        145.0, kZhuang},
       [](const Points& p) { return p.pair("fw"); },
       {"fw_r", "fw_l"}},
      {{"BW", "bitragion width", "t-t", U::mm, "ears", false, 125.0, 165.0, kFarkas},
       [](const Points& p) { return p.pair("t"); },
       {"t_r", "t_l"}},
      {{"EH", "ear height", "sa-sba", U::mm, "ears", false, 48.0, 75.0, kFarkas},
       [](const Points& p) { return p.bi("sa", "sba"); },
       {"sa_r", "sa_l", "sba_r", "sba_l"}},
      {{"B", "bigonial breadth", "go-go", U::mm, "mask", false, 85.0, 135.0, kZhuang},
       [](const Points& p) { return p.pair("go"); },
       {"go_r", "go_l"}},
      {{"BB", "bizygomatic breadth", "zy-zy", U::mm, "mask", false, 115.0, 150.0, kMethod},
       [](const Points& p) { return p.pair("zy"); },
       {"zy_r", "zy_l"}},
      {{"F", "facial index", "n-gn / zy-zy x100", U::index, "mask", false, 75.0, 100.0, kFarkas},
       [](const Points& p) { return 100.0 * p.d("n", "gn") / p.pair("zy"); },
       {"n", "gn", "zy_r", "zy_l"}},
      {{"N", "nasal index", "al-al / n-sn x100", U::index, "nose", false, 55.0, 90.0, kFarkas},
       [](const Points& p) { return 100.0 * p.pair("al") / p.d("n", "sn"); },
       {"al_r", "al_l", "n", "sn"}},
      {{"MFW", "mouth-face width index", "ch-ch / zy-zy x100", U::index, "mouth", false, 30.0, 46.0, kFarkas},
       [](const Points& p) { return 100.0 * p.pair("ch") / p.pair("zy"); },
       {"ch_r", "ch_l", "zy_r", "zy_l"}},
      {{"BWFH", "biocular width / total face height index", "ex-ex / tr-gn x100", U::index, "eyes", false,
        40.0, 58.0, kDerived},
       [](const Points& p) { return 100.0 * p.pair("ex") / p.d("tr", "gn"); },
       {"ex_r", "ex_l", "tr", "gn"}},
      {{"LL", "lip length", "ch-ch", U::mm, "mouth", false, 40.0, 60.0, kMethod},
       [](const Points& p) { return p.pair("ch"); },
       {"ch_r", "ch_l"}},
      {{"MaxFB", "maximum frontal breadth", "widest forehead breadth (fixed vertex pair)", U::mm, "mask",
        false, 95.0, 135.0, kZhuang},
       [](const Points& p) { return p.pair("mfb"); },
       {"mfb_r", "mfb_l"}},
      {{"ID", "interpupillary distance", "p-p", U::mm, "eyes", false, 54.0, 74.0, kZhuang},
       [](const Points& p) { return p.pair("p"); },
       {"p_r", "p_l"}},
      {{"NP", "nose protrusion", "sn-prn", U::mm, "nose", false, 14.0, 28.0, kFarkas},
       [](const Points& p) { return p.d("sn", "prn"); },
       {"sn", "prn"}},
      {{"NL", "nose length", "n-prn", U::mm, "nose", false, 38.0, 62.0, kFarkas},
       [](const Points& p) { return p.d("n", "prn"); },
       {"n", "prn"}},
      {{"NB", "nose breadth", "al-al", U::mm, "nose", false, 26.0, 45.0, kFarkas},
       [](const Points& p) { return p.pair("al"); },
       {"al_r", "al_l"}},
      {{"EF", "eye fissure index", "ps-pi / en-ex x100", U::index, "eyes", true, 20.0, 50.0, kFarkas},
       [](const Points& p) { return 100.0 * p.bi("ps", "pi") / p.bi("en", "ex"); },
       {"ps_r", "ps_l", "pi_r", "pi_l", "en_r", "en_l", "ex_r", "ex_l"}},
      {{"MinFB", "minimum frontal breadth", "ft-ft", U::mm, "mask", true, 90.0, 130.0, kFarkas},
       [](const Points& p) { return p.pair("ft"); },
       {"ft_r", "ft_l"}},
  };
  return e;
}

// The home parts of every measurement, and why (lib/README.md §6). Landmarks on other parts (the nasion
// and maxillofrontale on the mask for the nose's proportions) are anchors of the edit, not parts to move.
struct Home {
  const char* abbr;
  std::vector<std::string> parts;
  const char* reason;
};
const std::vector<Home>& home_table() {
  const char* nose = "a proportion of the nose; the nasion and maxillofrontale it reads are its anchors";
  static const std::vector<Home> h = {
      {"NWRW", {"nose"}, nose},
      {"NWLB", {"nose"}, nose},
      {"NWWN", {"nose"}, "a proportion of the nose (alae and nostrils)"},
      {"NRTP", {"nose"}, nose},
      {"NBTP", {"nose"}, nose},
      {"NWTP", {"nose"}, "a proportion of the nose (alae and tip)"},
      {"NRLB", {"nose"}, nose},
      {"NRWN", {"nose"}, nose},
      {"NBWN", {"nose"}, nose},
      {"WNTP", {"nose"}, "a proportion of the nose (alar curvature and tip)"},
      {"PW", {"mouth"}, "the philtrum's crests lie on the upper lip"},
      {"FH", {"mask"}, "a height of the face (nasion to chin)"},
      {"OIW", {"eyes"}, "a distance between the eyes' corners"},
      {"OFL", {"eyes"}, "the length of the eye fissures"},
      {"OBW", {"eyes"}, "a distance between the eyes' corners"},
      {"NH", {"nose"}, "the nose's height; the nasion it reads is its anchor"},
      {"FW", {"mask"}, "a breadth of the face (the jaw)"},
      {"BW", {"ears"}, "the distance between the tragions, on the ears"},
      {"EH", {"ears"}, "the ears' height"},
      {"B", {"mask"}, "a breadth of the face (the jaw's angles)"},
      {"BB", {"mask"}, "a breadth of the face (the cheekbones)"},
      {"F", {"mask"}, "face height over face breadth: both the face's"},
      {"N", {"nose"}, "nose breadth over nose height; the nasion is its anchor"},
      {"MFW", {"mouth", "mask"}, "mouth width over face breadth: the mouth and the face by definition"},
      {"BWFH", {"eyes", "mask"}, "biocular width over face height: the eyes and the face by definition"},
      {"LL", {"mouth"}, "the distance between the mouth's corners"},
      {"MaxFB", {"mask"}, "a breadth of the forehead"},
      {"ID", {"eyes"}, "the distance between the pupils"},
      {"NP", {"nose"}, "the nose tip's protrusion"},
      {"NL", {"nose"}, "the nose's length; the nasion it reads is its anchor"},
      {"NB", {"nose"}, "the distance between the alae"},
      {"EF", {"eyes"}, "the eye fissure's height over its length"},
      {"MinFB", {"mask"}, "a breadth of the forehead (the temples)"},
  };
  return h;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

}  // namespace

const std::vector<MeasurementDef>& measurement_table() {
  static const std::vector<MeasurementDef> t = [] {
    std::vector<MeasurementDef> out;
    const auto& homes = home_table();
    for (std::size_t i = 0; i < entries().size(); ++i) {
      const Def& e = entries()[i].def;
      MeasurementDef d{e.abbr,     e.name,     e.definition,  e.unit, e.part, e.paper_rejected,
                       e.norm_min, e.norm_max, e.norm_source, {},     {}};
      // One row per measurement, in the same order; the paper mode's part is the first home part.
      if (homes.size() != entries().size() || d.abbr != homes[i].abbr || homes[i].parts.front() != d.part)
        throw Error("internal: the home-part table does not follow the measurement table at " + d.abbr);
      d.home = homes[i].parts;
      d.home_reason = homes[i].reason;
      out.push_back(std::move(d));
    }
    return out;
  }();
  return t;
}

int measurement_index(const std::string& abbr) {
  const auto& t = measurement_table();
  for (std::size_t i = 0; i < t.size(); ++i)
    if (lower(t[i].abbr) == lower(abbr)) return static_cast<int>(i);
  std::string known;
  for (const auto& d : t) known += (known.empty() ? "" : ", ") + d.abbr;
  throw Error("unknown measurement '" + abbr + "' (known: " + known + ")");
}

namespace {

Eigen::VectorXd measure_points(const Points& p) {
  if (p.V.rows() != p.lm.vertex_count) {
    throw Error("mesh has " + std::to_string(p.V.rows()) + " vertices but the landmarks are for " +
                std::to_string(p.lm.vertex_count));
  }
  const auto& e = entries();
  Eigen::VectorXd out(static_cast<Eigen::Index>(e.size()));
  for (std::size_t i = 0; i < e.size(); ++i) out(static_cast<Eigen::Index>(i)) = e[i].value(p);
  return out;
}

}  // namespace

Eigen::VectorXd measure_all(const mesh::Vertices& V, const Landmarks& landmarks) {
  return measure_points(Points{V, landmarks});
}

Eigen::VectorXd measure_all(const mesh::Vertices& V, const Landmarks& landmarks,
                            const Eigen::MatrixX3d& offsets) {
  if (offsets.rows() != static_cast<Eigen::Index>(landmarks.items.size()))
    throw Error("landmark offsets: " + std::to_string(offsets.rows()) + " rows for " +
                std::to_string(landmarks.items.size()) + " landmarks");
  return measure_points(Points{V, landmarks, &offsets});
}

double measure_one(int m, const mesh::Vertices& V, const Landmarks& landmarks) {
  const auto& e = entries();
  if (m < 0 || m >= static_cast<int>(e.size()))
    throw Error("measurement index " + std::to_string(m) + " out of range");
  return e[static_cast<std::size_t>(m)].value(Points{V, landmarks});
}

const std::vector<std::string>& measurement_landmark_names(int m) {
  if (m < 0 || m >= static_cast<int>(entries().size())) throw Error("measurement index out of range");
  return entries()[static_cast<std::size_t>(m)].landmarks;
}

std::vector<int> measurement_vertices(int m, const Landmarks& landmarks) {
  std::set<int> out;
  for (const auto& name : entries().at(static_cast<std::size_t>(m)).landmarks)
    for (int v : landmarks.at(name).vertices) out.insert(v);
  return {out.begin(), out.end()};
}

std::string home_text(const MeasurementDef& def) {
  std::string out;
  for (const auto& h : def.home) out += (out.empty() ? "" : "+") + h;
  return out;
}

const char* unit_symbol(Unit u) {
  switch (u) {
    case Unit::mm:
      return "mm";
    case Unit::ratio:
      return "ratio";
    case Unit::index:
      return "index";
  }
  return "";
}

std::string measurements_csv(const Eigen::VectorXd& values) {
  const auto& table = measurement_table();
  if (values.size() != static_cast<Eigen::Index>(table.size()))
    throw Error("measurements_csv: " + std::to_string(values.size()) + " values for " +
                std::to_string(table.size()) + " measurements");
  std::string out = "abbr,name,value,unit,norm_min,norm_max,in_norm,home\n";
  for (std::size_t i = 0; i < table.size(); ++i) {
    const auto& d = table[i];
    const double v = values(static_cast<Eigen::Index>(i));
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s,%s,%.4f,%s,%g,%g,%s,%s\n", d.abbr.c_str(), d.name.c_str(), v,
                  unit_symbol(d.unit), d.norm_min, d.norm_max,
                  (v >= d.norm_min && v <= d.norm_max) ? "yes" : "no", home_text(d).c_str());
    out += buf;
  }
  return out;
}

}  // namespace partface::measure
