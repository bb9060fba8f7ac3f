#pragma once
// The values the paper states, each with its table or figure, for the report to print beside ours.
// Pairs are (female, male) where the paper reports both cohorts; mm unless said.
#include <array>

#include "partface/parts/mask.hpp"

namespace partface::experiments::paper {

struct Cohorts {
  double female = 0, male = 0;
};

// Table 1: eigenvectors selected per part (eyes, nose, mouth, ears, mask order of parts::Part).
inline constexpr std::array<Cohorts, parts::kNumParts> kTable1 = {
    {{10, 5}, {6, 6}, {9, 10}, {14, 16}, {7, 9}}};
// Table 3: measurements selected per part.
inline constexpr std::array<Cohorts, parts::kNumParts> kTable3 = {
    {{20, 12}, {12, 15}, {8, 8}, {15, 11}, {11, 10}}};
// §8.1: the global error at 0 eigenvectors, the greedy steps to the 1 mm stop, the validation median after
// it.
inline constexpr Cohorts kErrorAtZero = {2.00, 2.13};
inline constexpr Cohorts kSelectionSteps = {46, 46};
inline constexpr Cohorts kValidationMedian = {1.33, 1.48};

// Fig. 16: Nose Height on the mean face, the target (train maximum), the synthesised nose, after blending.
struct NoseHeight {
  double mean_face, target, synthesized, blended;
};
inline constexpr NoseHeight kFig16 = {45.09, 70.11, 70.11, 58.53};

// The colour ranges of the locality figures (the upper end of each figure's colour bar).
inline constexpr double kFig9RangeMm = 8.5;    // Lip Length +5 mm (Fig. 9 and 11)
inline constexpr double kFig10RangeMm = 5.0;   // Nose Breadth +3 mm
inline constexpr double kFig12RangeMm = 14.0;  // Bizygomatic Breadth +6 mm

}  // namespace partface::experiments::paper
