// viewer: offscreen rendering produces the picture it claims (real pixels, run under xvfb-run).
#include <gtest/gtest.h>

#include <vtkImageData.h>
#include <vtkPNGReader.h>
#include <vtkSmartPointer.h>

#include "partface/data/ict.hpp"
#include "partface/measure/landmarks.hpp"
#include "partface/parts/mask.hpp"
#include "partface/viewer/part_figure.hpp"
#include "support/test_support.hpp"

using namespace partface;
using partface::test::TempDir;

namespace {

struct Image {
  int w = 0, h = 0;
  std::vector<Eigen::Vector3d> rgb;  // row-major from the bottom (VTK order)
  Eigen::Vector3d at(int x, int y) const { return rgb[static_cast<std::size_t>(y * w + x)]; }
};

Image read_png(const std::filesystem::path& file) {
  auto reader = vtkSmartPointer<vtkPNGReader>::New();
  reader->SetFileName(file.c_str());
  reader->Update();
  vtkImageData* img = reader->GetOutput();
  int dims[3];
  img->GetDimensions(dims);
  Image out;
  out.w = dims[0];
  out.h = dims[1];
  for (int y = 0; y < out.h; ++y)
    for (int x = 0; x < out.w; ++x) {
      auto* p = static_cast<unsigned char*>(img->GetScalarPointer(x, y, 0));
      out.rgb.emplace_back(p[0] / 255.0, p[1] / 255.0, p[2] / 255.0);
    }
  return out;
}

// Pixels whose hue is close to `c` (shading scales brightness, so compare normalised colours).
int count_like(const Image& img, const Eigen::Vector3d& c, int x0, int x1, int y1 = -1) {
  int n = 0;
  const Eigen::Vector3d target = c / c.norm();
  for (int y = 0; y < (y1 < 0 ? img.h : y1); ++y)
    for (int x = x0; x < x1; ++x) {
      const Eigen::Vector3d p = img.at(x, y);
      if (p.norm() < 0.2) continue;
      if ((p / p.norm() - target).norm() < 0.08) ++n;
    }
  return n;
}

}  // namespace

TEST(PartFigure, FrontAndSideViewsShowThePartsWhereTheyAre) {
  PARTFACE_REQUIRE_ICT(dir);
  const mesh::Mesh neutral = data::load_ict_neutral(dir);
  const auto mask = parts::read_mask(test::source_dir() / "scans/ict/mask.json", neutral);
  TempDir tmp;
  viewer::render_parts_png(neutral, mask, nullptr, 800, 400, tmp / "parts.png");
  const Image img = read_png(tmp / "parts.png");
  ASSERT_EQ(img.w, 800);
  ASSERT_EQ(img.h, 400);
  const auto& colors = viewer::part_colors();
  const int nose_front = count_like(img, colors[1], 0, 400), nose_side = count_like(img, colors[1], 400, 800);
  const int ears_front = count_like(img, colors[3], 0, 400), ears_side = count_like(img, colors[3], 400, 800);
  EXPECT_GT(nose_front, 300);
  EXPECT_GT(nose_side, 100);
  EXPECT_GT(ears_side, ears_front);  // the auricle faces sideways
  EXPECT_GT(ears_side, 500);
  // In the front view the nose is in the middle columns: none of its colour in the outer thirds (below the
  // legend, which takes the top of the left panel).
  EXPECT_EQ(count_like(img, colors[1], 0, 120, 260) + count_like(img, colors[1], 280, 400, 260), 0);
  // The background stays white.
  EXPECT_GT(img.at(2, 2).minCoeff(), 0.98);
}
