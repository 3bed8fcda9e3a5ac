// The default (fast) sphere detector: threshold, run-length connected components over
// the bright pixels only, and a sub-pixel centre per blob.
//
// Why not the papers' circular Hough transform (hough_detector.h) on the hot path: the
// CHT touches every pixel several times (gradients, votes over a radius range) while the
// markers cover well under 1 % of a frame. Here not even the whole frame is read: a coarse
// scan reads every scan_row_step-th row (a marker of radius r_min spans at least that
// many rows), with SSE2 masks per 16 bytes; from the bright blocks it finds, a flood over
// 64-pixel blocks (cache lines) reads each blob's component whole; only the pixels around
// each blob are read again for the centre.
//
// Pipeline per frame:
//   1. threshold T: fixed, automatic (background median + noise from a sparse sample of
//      the frame) or adaptive (the same per 64x64 tile, the lowest neighbouring tile's
//      background so a large marker does not raise its own tile's threshold);
//   2. on the rows the coarse scan and the flood read, runs of pixels > T, joined into
//      8-connected components by union-find (Haralick-Shapiro run-length labelling);
//      area, bounding box, moments per component;
//   3. per component within the size range: the sub-pixel centre (see BlobCenterMethod)
//      over a disc window around the blob, the radius, the roundness (minor/major axis
//      ratio from the second moments), a score;
//   4. flags: `clipped` when the blob or its window touches the image border (its centre
//      would be biased: the caller decides), `merged` when a blob is too elongated for one
//      sphere but has the area of several (touching spheres).
//
// Pixel convention: the centre of pixel (col, row) is (u, v) = (col, row).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "ocelli/detect/sphere_detector.h"
#include "ocelli/scene/detection.h"

namespace ocelli {

enum class ThresholdMode {
  kFixed,     // pixels > fixed_threshold
  kAuto,      // pixels > background + max(k_sigma * noise, min_contrast), whole frame
  kAdaptive,  // the same per tile (uneven background, vignetting)
};

enum class BlobCenterMethod {
  // Intensity-weighted centroid over a disc window around the blob, the local
  // background (a ring outside the window) subtracted and no clipping of the weights,
  // so noise stays unbiased. For an anti-aliased disc this is its area centroid, the
  // quantity sphere_center.h corrects exactly. Measured best on rendered frames (see
  // docs/detection.md), the default.
  kWeightedCentroid,
  // Sub-pixel edge points (half-level crossings along rays from the centroid) and a
  // direct least-squares ellipse fit (Fitzgibbon et al. 1999, Halir-Flusser form).
  // Less sensitive to uneven shading (lit balls), noisier on small blobs.
  kEdgeEllipseFit,
  // Chosen per blob from its profile: the weighted centroid for an evenly bright disc
  // (retro-reflective markers), the edge ellipse where the brightness leans to one side
  // (a ball lit by a lamp: its weighted centroid lies further from the centroid of its
  // thresholded area than an even disc's pixelation would put it), refined
  // by the shaded-sphere fit (shading_fit_iterations). The default: unbiased for both kinds
  // of target.
  kAuto,
};

struct BlobDetectorOptions {
  ThresholdMode threshold_mode = ThresholdMode::kAuto;
  // kFixed: grey level; pixels strictly above it are bright.
  int fixed_threshold = 60;
  // kAuto / kAdaptive: threshold = background + max(auto_k_sigma * noise_sigma,
  // min_contrast). Background: the median of a sparse sample (every sample_step-th
  // pixel of every sample_step-th row); noise: from the differences of horizontal
  // neighbours at the same places (blind to smooth background changes).
  double auto_k_sigma = 8.0;
  double min_contrast = 20.0;
  int sample_step = 8;
  // kAdaptive: tile side in pixels (a multiple of 32).
  int adaptive_tile_px = 64;

  // Coarse row scan: only every scan_row_step-th row (and the first and last
  // scan_row_step rows) is read whole; the blobs are then flooded from the bright
  // pixels of those rows, reading only the cache lines they touch. A blob spanning at
  // least scan_row_step rows always crosses a scanned row and is found whole.
  // 0: floor(2 min_radius_px - 2): a disc of radius r >= r_min, thresholded anywhere
  // up to its half-covered rim pixels, spans at least 2 r - 2 rows; smaller blobs are
  // rejected anyway. 1 reads every row.
  int scan_row_step = 0;

  // Accepted radius range of one sphere's image, pixels.
  double min_radius_px = 3.0;
  double max_radius_px = 40.0;
  // Minor/major axis ratio from the second moments. A sphere 20 degrees off the optical
  // axis images as an ellipse of ratio about cos(20 deg) = 0.94; two touching equal
  // discs give 0.45.
  double min_roundness = 0.75;
  // A blob rounder than min_roundness is one sphere; one less round but with an area of
  // at least merged_min_area_factor discs of its minor radius is flagged `merged`
  // (touching spheres); anything else is rejected.
  double merged_min_area_factor = 1.5;
  // Report clipped / merged blobs (flagged) rather than dropping them.
  bool report_clipped = true;
  bool report_merged = true;

  BlobCenterMethod center_method = BlobCenterMethod::kAuto;
  // kAuto: the lean (px) of the weighted centroid from the thresholded area's centroid
  // above which a blob counts as unevenly lit: max(auto_lean_px * sqrt(3 / radius),
  // auto_lean_fraction * radius). An evenly bright disc leans by its noise and by the
  // pixelation of its thresholded area, which falls as 1 / sqrt(radius) (up to about
  // 0.25 px at a radius of 3 px, 0.21 at 4-6 px, 0.11 at 10-16 px on the standard frames);
  // the simulator's lit_ball leans by 0.07-0.13 of its radius (0.30 px at 4 px).
  double auto_lean_px = 0.3;
  // kEdgeEllipseFit (and kAuto's edge fits): each ray's edge point is where the grey
  // crosses background + edge_level * (grey 1.5 px inside - background). Below one half
  // the crossing depends less on how the shading falls off in the rim's last pixel (a lit
  // ball darkens steeply towards its limb on the side away from the light).
  double edge_level = 0.2;
  // Edge fits: passes of rays; every pass after the first casts them from the previous
  // pass's ellipse centre and radius (the thresholded blob's centroid, where the first
  // pass starts, leans to a lit side).
  int edge_passes = 2;
  // kAuto, unevenly lit blobs: Gauss-Newton passes of the shaded-sphere fit started from
  // the edge fit's ellipse (0: the edge fit alone). It fits the pixels around the blob with
  // the image of a matte sphere under one distant light: an elliptic silhouette, inside it
  // Lambert's a + max(0, p wx + q wy + s wz) with the normal w of the ellipse's hemisphere
  // (the light and ambient level free), outside the local background; rim pixels are
  // integrated over 2 x 2 sub-pixels. The edge fit leans to the lit side, where the
  // shading climbs steeply inwards from the limb and moves its level crossings out: on the
  // lit paper-helix-z-3 its 2-D bias of up to 0.037 px per axis becomes 0.005 px, the
  // tracked RMSE 0.026 mm becomes 0.009 mm (another lamp: 0.020 -> 0.007 mm). About
  // 100 us of CPU per lit blob of radius 8-14 px; 3 passes leave some large blobs
  // unconverged (docs/detection.md).
  int shading_fit_iterations = 4;
  double auto_lean_fraction = 0.05;
  // The centre window is a disc of radius (blob radius + window_margin_px), the blob
  // radius from the thresholded area plus half a pixel: it must hold the anti-aliased
  // rim (one pixel) and some background. Every background pixel inside adds noise.
  // Measured on 900 rendered spheres (radii 4-25 px, noise 2 grey): one pass with 1.5
  // gives 0.0089 px RMSE, as two passes with 2.5 did, at three quarters of the time;
  // 2.5 in one pass gives 0.0098.
  double window_margin_px = 1.5;
  // > 0: weights (grey - background) are clamped at saturation_fraction * (core -
  // background), core = the mean grey of the blob's inner half, so a limb-darkened or
  // shaded blob weighs like a flat disc. Measured slightly worse than no clamping on the
  // simulator's retro-reflective markers (0.0118 vs 0.0094 px RMSE), hence off (0).
  double saturation_fraction = 0;
  // Passes of the centroid: each re-centres the window on the previous pass's centre
  // (the first on the thresholded blob's centroid). Blurred or strongly shaded blobs
  // gain from 2 with a wider margin.
  int centroid_iterations = 1;

  // Safety caps: a frame with more runs than this (a light pointed at the camera, a
  // white frame) is given up (no detections) instead of taking unbounded time.
  int max_runs = 200000;
  int max_detections = 512;

  // The first value out of range, named ("fixed_threshold 1000"); empty when all are
  // in range. Check throws CheckError with it (for values no user gave).
  std::string Validate() const;
  void Check() const;
  bool operator==(const BlobDetectorOptions&) const = default;
};

// Per-frame figures, for diagnostics and tests.
struct BlobDetectorStats {
  double background = 0;   // grey level (kAuto/kFixed: whole frame; kAdaptive: median tile)
  double noise_sigma = 0;  // grey levels
  double threshold = 0;    // kAdaptive: median tile threshold
  int num_runs = 0;
  int num_components = 0;
  int num_rejected = 0;  // components outside the size range or not round
  bool gave_up = false;  // more than max_runs runs
};

class BlobDetector final : public SphereDetector {
 public:
  explicit BlobDetector(const BlobDetectorOptions& options = {});

  void Detect(const cv::Mat& image, std::vector<Detection>* detections) override;
  std::string_view Name() const override { return "fast"; }

  const BlobDetectorOptions& options() const { return options_; }
  const BlobDetectorStats& last_stats() const { return stats_; }

 private:
  struct Run {
    int32_t x0, x1, y;  // [x0, x1) on row y
  };
  struct Component {
    double area = 0, sx = 0, sy = 0;         // pixel count and the sums of x and y
    int64_t n_px = 0, sum_x = 0, sum_y = 0;  // the same, summed exactly over the runs
    int x_min = 0, x_max = 0, y_min = 0, y_max = 0;
  };
  struct Refined {
    Eigen::Vector2d center = Eigen::Vector2d::Zero();
    double radius = 0;
    double roundness = 0;
    double minor_radius = 0;
    double contrast = 0;
    bool window_clipped = false;
    bool ok = false;
    // The edge fit's: the standard error of its centre per axis (px), from the scatter
    // of its edge points about the fitted ellipse.
    double center_se = 0;
  };

  void SizeForFrame(int width, int height);
  void SampleRows(const cv::Mat& image);
  void ComputeThresholds(const cv::Mat& image);
  void ScanRows(const cv::Mat& image);
  void ExtractRuns(const cv::Mat& image);
  void LabelRuns();
  Refined RefineCentroid(const cv::Mat& image, const Component& c) const;
  bool RefineEdgeEllipse(const cv::Mat& image, const Component& comp, Refined* r) const;
  // From the edge fit's result in *r; false (r untouched) if the fit fails.
  bool RefineShadedSphere(const cv::Mat& image, Refined* r) const;
  // (b0, gx, gy): the background plane around c, b = b0 + gx (x - cx) + gy (y - cy).
  Eigen::Vector3d LocalBackground(const cv::Mat& image, const Eigen::Vector2d& c, double r0,
                                  double r1) const;
  struct BackgroundRing;
  int TileThreshold(int x, int y) const;
  int ScanRowStep() const;
  uint64_t BlockMask(const cv::Mat& image, int y, int b) const;

  BlobDetectorOptions options_;
  // How far outside a straight edge its edge_level crossing lies (px): the edge's profile
  // is the pixel's box convolved with the bilinear interpolation's triangle, and the
  // crossing of level f is that kernel's (1 - f) quantile (0 at f = 1/2, 0.44 px at 0.2).
  // Subtracted from the edge fit's radius, which the sphere-centre correction uses.
  double edge_radius_offset_px_ = 0;
  BlobDetectorStats stats_;
  // Work buffers, reused frame after frame.
  std::vector<Run> runs_;
  // The coarse scan and the flood (see ScanRows, ExtractRuns); sized for the frame.
  int flood_width_ = 0, flood_height_ = 0, blocks_per_row_ = 0, block_words_ = 0;
  std::vector<int32_t> scanned_rows_;
  std::vector<uint8_t> block_scan_threshold_;  // lowest threshold of each block, per tile row
  struct SeedBlock {
    int32_t y, b;
    uint64_t mask;
  };
  std::vector<SeedBlock> seed_blocks_;  // the bright blocks of the scanned rows
  std::vector<uint64_t> block_mask_;    // bright pixels of each visited block (else stale)
  std::vector<uint64_t> row_blocks_;    // visited blocks, a bit each (else 0)
  std::vector<uint64_t> rows_visited_;  // rows holding a visited block, a bit each
  std::vector<uint64_t> pending_;       // visited blocks whose mask is not read yet (else 0)
  std::vector<int32_t> row_queue_;      // rows with pending blocks, in the order they got them
  std::vector<uint64_t> spread_words_;  // one row's bright / edge / target words (scratch)
  std::vector<int32_t> row_begin_;      // index of the first run of each row (+1 sentinel)
  std::vector<int32_t> parent_;         // union-find over runs
  std::vector<int32_t> comp_of_root_;
  std::vector<Component> comps_;
  std::vector<uint32_t> histogram_;
  std::vector<uint32_t> diff_histogram_;
  std::vector<uint32_t> sample_histograms_;  // 4 value + 4 difference histograms
  std::vector<int32_t> tile_of_group_;       // tile column of each 16-pixel group
  std::vector<int32_t> tile_row_of_y_;       // tile row of each image row
  std::vector<uint8_t> tile_threshold_;      // per tile (all tiles equal unless kAdaptive)
  std::vector<double> tile_background_;
  std::vector<uint32_t> tile_histogram_;
  std::vector<double> tile_low_;
  int tiles_x_ = 0, tiles_y_ = 0, tile_px_ = 0;
  mutable std::vector<Eigen::Vector2d> edge_points_;
  double noise_sigma_ = 0;
};

std::string_view ThresholdModeName(ThresholdMode m);
bool ThresholdModeFromName(std::string_view name, ThresholdMode* m);
std::string_view BlobCenterMethodName(BlobCenterMethod m);
bool BlobCenterMethodFromName(std::string_view name, BlobCenterMethod* m);

}  // namespace ocelli
