#pragma once
// The 33 anthropometric measurements of lib/README.md §6 (the paper's Table 2), computed from landmarks.
// Distances in the mesh's unit (mm in PartFace), ratios unitless, indices x100.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "partface/measure/landmarks.hpp"

namespace partface::measure {

enum class Unit { mm, ratio, index };

struct MeasurementDef {
  std::string abbr;        // "NB"
  std::string name;        // "nose breadth"
  std::string definition;  // "al-al"
  Unit unit;
  std::string part;     // the facial part the measurement describes (paper mode's edit target): home.front()
  bool paper_rejected;  // EF and MinFB were never selected in the paper
  double norm_min, norm_max;  // plausible adult range (see norm_source)
  std::string norm_source;
  // The home parts (lib/README.md §6, "home parts"): the parts a default local edit of the measurement moves
  // and its locality is measured against, from what it measures (a nose proportion: the nose; a face
  // breadth: the mask; an index of two parts by its definition: both). A property of the measurement, not
  // of a template's mask: every template gets the same table. Part names, in part order.
  std::vector<std::string> home;
  std::string home_reason;  // why, in a few words
};

// The 33 definitions in lib/README.md §6 order.
const std::vector<MeasurementDef>& measurement_table();

// Index of an abbreviation (case-insensitive, "MaxFB" or "maxfb"); throws partface::Error when unknown.
int measurement_index(const std::string& abbr);

// All 33 values for one face (V: #V by 3 in mm).
Eigen::VectorXd measure_all(const mesh::Vertices& V, const Landmarks& landmarks);

// The same with each landmark moved: offsets is #landmarks by 3 (mm, in landmarks.items order), added to
// the positions (landmark noise of a scan's annotation).
Eigen::VectorXd measure_all(const mesh::Vertices& V, const Landmarks& landmarks,
                            const Eigen::MatrixX3d& offsets);

// One measurement's value (the same as measure_all(V, landmarks)(measurement), without the other 32).
double measure_one(int measurement, const mesh::Vertices& V, const Landmarks& landmarks);

// The landmark names a measurement uses ("al_r", "al_l" for NB).
const std::vector<std::string>& measurement_landmark_names(int measurement);

// Vertices each measurement's value depends on (its "measurement vertices", used by SPLOCS locality).
std::vector<int> measurement_vertices(int measurement, const Landmarks& landmarks);

const char* unit_symbol(Unit u);

// The home parts as one word: "nose", "mouth+mask".
std::string home_text(const MeasurementDef& def);
// The 33 values (measure_all's order) as CSV: abbr,name,value,unit,norm_min,norm_max,in_norm,home.
std::string measurements_csv(const Eigen::VectorXd& values);

}  // namespace partface::measure
