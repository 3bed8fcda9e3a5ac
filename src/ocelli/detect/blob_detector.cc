#include "ocelli/detect/blob_detector.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>

#include "ocelli/detect/ellipse_fit.h"
#include "ocelli/detect/row_moments.h"
#include "ocelli/util/check.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace ocelli {

namespace {

// Tiles are a multiple of this wide, so every 16-pixel vector lies in one tile.
constexpr int kChunk = 32;
// The flood's unit: 64 pixels, one cache line of an 8-bit row (cv::Mat rows of a
// multiple of 64 bytes start on a line).
constexpr int kBlock = 64;

// Bit i set when p[i] > t, for 16 pixels: p > t <=> max(p, t + 1) == p (t <= 254).
inline uint32_t BrightMask16(const uint8_t* p, uint8_t t) {
#if defined(__SSE2__)
  const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i t1 = _mm_set1_epi8(static_cast<char>(t + 1));
  return static_cast<uint32_t>(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t1), v)));
#else
  uint32_t m = 0;
  for (int i = 0; i < 16; ++i) m |= static_cast<uint32_t>(p[i] > t) << i;
  return m;
#endif
}

// Bit i set when p[i] > t, for 64 pixels of one threshold.
inline uint64_t BrightMask64(const uint8_t* p, uint8_t t) {
  return static_cast<uint64_t>(BrightMask16(p, t)) |
         static_cast<uint64_t>(BrightMask16(p + 16, t)) << 16 |
         static_cast<uint64_t>(BrightMask16(p + 32, t)) << 32 |
         static_cast<uint64_t>(BrightMask16(p + 48, t)) << 48;
}

// Whether any of 64 pixels is > t: their maximum against t, one compare for the block.
inline bool AnyAbove64(const uint8_t* p, uint8_t t) {
#if defined(__SSE2__)
  auto load = [&](int k) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16 * k)); };
  const __m128i v = _mm_max_epu8(_mm_max_epu8(load(0), load(1)), _mm_max_epu8(load(2), load(3)));
  const __m128i t1 = _mm_set1_epi8(static_cast<char>(t + 1));
  return _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t1), v)) != 0;
#else
  for (int i = 0; i < 64; ++i)
    if (p[i] > t) return true;
  return false;
#endif
}

#if defined(__SSE2__)
// Whether any of 128 pixels (two blocks, p 16-byte aligned) is > t, t_vec holding t in
// every lane: aligned loads fold into the maxima (SSE2 has no unaligned memory operands),
// and v > t somewhere <=> the saturating v - t is not all zero.
inline bool AnyAbove128Aligned(const uint8_t* p, __m128i t_vec) {
  auto load = [&](int k) { return _mm_load_si128(reinterpret_cast<const __m128i*>(p + 16 * k)); };
  __m128i v = load(0);
  for (int k = 1; k < 8; ++k) v = _mm_max_epu8(v, load(k));
  return _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_subs_epu8(v, t_vec), _mm_setzero_si128())) != 0xFFFF;
}
#endif

// Whether any of p[0, n) is > t, n >= 16 (the last load overlaps the one before).
inline bool AnyAboveSpan(const uint8_t* p, int n, uint8_t t) {
#if defined(__SSE2__)
  auto load = [&](int k) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + k)); };
  __m128i v = load(n - 16);
  for (int k = 0; k + 16 < n; k += 16) v = _mm_max_epu8(v, load(k));
  const __m128i t1 = _mm_set1_epi8(static_cast<char>(t + 1));
  return _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t1), v)) != 0;
#else
  for (int i = 0; i < n; ++i)
    if (p[i] > t) return true;
  return false;
#endif
}

inline uint32_t BrightMaskTail(const uint8_t* p, int n, uint8_t t) {
  uint32_t m = 0;
  for (int i = 0; i < n; ++i) m |= static_cast<uint32_t>(p[i] > t) << i;
  return m;
}

// floor(v) and ceil(v) for |v| < 2^31 (image coordinates give far less), exactly
// std::floor / std::ceil. Those handle every double and take about 12 instructions on
// SSE2 (no roundsd); the refinement's disc takes four a row.
inline int FloorToInt(double v) {
  const int i = static_cast<int>(v);  // towards zero
  return i - (v < i);
}
inline int CeilToInt(double v) {
  const int i = static_cast<int>(v);
  return i + (v > i);
}

// Sums over the integers x0 <= x < x1 of x, x^2 and x^3, exact, from Faulhaber's
// polynomials F_k(m) = sum_{j<=m} j^k, whose differences F_k(m) - F_k(m - 1) = m^k hold for
// negative m too.
inline int64_t SumX(int x0, int x1) {
  return (int64_t{x1} - x0) * (int64_t{x0} + x1 - 1) / 2;  // the product is even
}
inline int64_t SumX2(int x0, int x1) {
  auto six_f2 = [](int64_t m) { return m * (m + 1) * (2 * m + 1); };
  return (six_f2(x1 - 1) - six_f2(x0 - 1)) / 6;
}
// |x| < 2^16 (F_3 = F_1^2 must fit int64).
inline int64_t SumX3(int x0, int x1) {
  auto f1 = [](int64_t m) { return m * (m + 1) / 2; };
  return f1(x1 - 1) * f1(x1 - 1) - f1(x0 - 1) * f1(x0 - 1);
}

inline int32_t Find(std::vector<int32_t>& parent, int32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];  // path halving
    i = parent[i];
  }
  return i;
}

inline void Union(std::vector<int32_t>& parent, int32_t a, int32_t b) {
  a = Find(parent, a);
  b = Find(parent, b);
  if (a == b) return;
  if (a < b) {
    parent[b] = a;
  } else {
    parent[a] = b;
  }
}

// Median and MAD of a 256-bin histogram.
void MedianMad(const uint32_t* hist, double* median, double* mad) {
  uint64_t total = 0;
  for (int i = 0; i < 256; ++i) total += hist[i];
  if (total == 0) {
    *median = 0;
    *mad = 0;
    return;
  }
  const uint64_t half = (total + 1) / 2;
  uint64_t acc = 0;
  int med = 0;
  for (; med < 256; ++med) {
    acc += hist[med];
    if (acc >= half) break;
  }
  acc = hist[med];
  int d = 0;
  while (acc < half && d < 256) {
    ++d;
    if (med - d >= 0) acc += hist[med - d];
    if (med + d < 256) acc += hist[med + d];
  }
  *median = med;
  *mad = d;
}

inline double Bilinear(const cv::Mat& img, double u, double v, bool* inside) {
  const int x0 = static_cast<int>(std::floor(u)), y0 = static_cast<int>(std::floor(v));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= img.cols || y0 + 1 >= img.rows) {
    *inside = false;
    return 0;
  }
  const double fx = u - x0, fy = v - y0;
  const uint8_t* r0 = img.ptr<uint8_t>(y0) + x0;
  const uint8_t* r1 = img.ptr<uint8_t>(y0 + 1) + x0;
  return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

}  // namespace

std::string BlobDetectorOptions::Validate() const {
  std::ostringstream os;
  if (!(fixed_threshold >= 0 && fixed_threshold < 255)) {
    os << "fixed_threshold " << fixed_threshold;
    return os.str();
  }
  if (!(auto_k_sigma >= 0)) {
    os << "auto_k_sigma " << auto_k_sigma;
    return os.str();
  }
  if (!(min_contrast > 0 && min_contrast < 255)) {
    os << "min_contrast " << min_contrast;
    return os.str();
  }
  if (!(sample_step >= 1)) {
    os << "sample_step " << sample_step;
    return os.str();
  }
  if (!(adaptive_tile_px >= kChunk && adaptive_tile_px % kChunk == 0)) {
    os << "adaptive_tile_px must be a positive multiple of 32: " << adaptive_tile_px;
    return os.str();
  }
  if (!(min_radius_px >= 1 && max_radius_px > min_radius_px)) {
    os << "radius range [" << min_radius_px << ", " << max_radius_px << "]";
    return os.str();
  }
  if (!(min_roundness > 0 && min_roundness <= 1)) {
    os << "min_roundness " << min_roundness;
    return os.str();
  }
  if (!(merged_min_area_factor >= 1)) {
    os << "merged_min_area_factor " << merged_min_area_factor;
    return os.str();
  }
  if (!(window_margin_px >= 1)) {
    os << "window_margin_px " << window_margin_px;
    return os.str();
  }
  if (!(saturation_fraction <= 1)) {
    os << "saturation_fraction " << saturation_fraction;
    return os.str();
  }
  if (!(centroid_iterations >= 1)) {
    os << "centroid_iterations " << centroid_iterations;
    return os.str();
  }
  if (!(max_runs > 0 && max_detections > 0)) {
    os << "max_runs / max_detections";
    return os.str();
  }
  if (!(shading_fit_iterations >= 0 && shading_fit_iterations <= 20)) {
    os << "shading_fit_iterations " << shading_fit_iterations << " (0..20)";
    return os.str();
  }
  if (!(edge_level > 0 && edge_level < 1) || edge_passes < 1 || !(auto_lean_px >= 0) ||
      !(auto_lean_fraction >= 0)) {
    os << "edge_level " << edge_level << " (0..1), edge_passes " << edge_passes
       << " (>= 1), auto_lean_px / auto_lean_fraction (>= 0)";
    return os.str();
  }
  return "";
}

void BlobDetectorOptions::Check() const {
  const std::string e = Validate();
  OCELLI_CHECK_MSG(e.empty(), e);
}

BlobDetector::BlobDetector(const BlobDetectorOptions& options) : options_(options) {
  options_.Check();
  histogram_.assign(256, 0);
  // P(U + T <= x), U uniform on [-1/2, 1/2] (the pixel), T triangular on [-1, 1] (bilinear
  // sampling), by the midpoint rule over T; the crossing of level f sits where the
  // coverage outside the edge is f, the (1 - f) quantile, found by bisection.
  auto cdf = [](double x) {
    constexpr int n = 400;
    double sum = 0;
    for (int i = 0; i < n; ++i) {
      const double t = -1 + (i + 0.5) * 2.0 / n;
      sum += (1 - std::abs(t)) * std::clamp(x - t + 0.5, 0.0, 1.0);
    }
    return sum * 2.0 / n;
  };
  double lo = -1.5, hi = 1.5;
  for (int it = 0; it < 50; ++it) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < 1 - options_.edge_level ? lo : hi) = mid;
  }
  edge_radius_offset_px_ = 0.5 * (lo + hi);
}

int BlobDetector::TileThreshold(int x, int y) const {
  return tile_threshold_[tile_row_of_y_[y] * tiles_x_ + x / tile_px_];
}

int BlobDetector::ScanRowStep() const {
  if (options_.scan_row_step > 0) return options_.scan_row_step;
  return std::max(1, static_cast<int>(std::floor(2 * options_.min_radius_px - 2)));
}

void BlobDetector::SizeForFrame(int W, int H) {
  // The scan's rows and the flood's buffers, made when the frame size changes: sized for
  // the whole frame, they never grow.
  if (W == flood_width_ && H == flood_height_) return;
  // The threshold tiles (one tile over the whole frame unless kAdaptive); the tile of
  // each 16-pixel group of a row and the tile row of each row, so that no block on the
  // hot paths divides to find its threshold.
  tile_px_ = options_.threshold_mode == ThresholdMode::kAdaptive ? options_.adaptive_tile_px
                                                                 : std::max(W, H) + kChunk;
  tiles_x_ = (W + tile_px_ - 1) / tile_px_;
  tiles_y_ = (H + tile_px_ - 1) / tile_px_;
  tile_of_group_.resize((W + 15) / 16);
  for (int g = 0; g < static_cast<int>(tile_of_group_.size()); ++g)
    tile_of_group_[g] = (16 * g) / tile_px_;
  tile_row_of_y_.resize(H);
  for (int y = 0; y < H; ++y) tile_row_of_y_[y] = y / tile_px_;
  const int row_step = ScanRowStep();
  const int nb = (W + kBlock - 1) / kBlock;
  flood_width_ = W;
  flood_height_ = H;
  blocks_per_row_ = nb;
  block_words_ = (nb + 63) / 64;
  block_mask_.assign(static_cast<size_t>(H) * nb, 0);
  row_blocks_.assign(static_cast<size_t>(H) * block_words_, 0);
  rows_visited_.assign((H + 63) / 64, 0);
  pending_.assign(static_cast<size_t>(H) * block_words_, 0);
  // A row is queued once each time it gets pending blocks, so at most once per block.
  row_queue_.reserve(static_cast<size_t>(H) * nb);
  spread_words_.assign(5 * static_cast<size_t>(block_words_), 0);
  scanned_rows_.clear();
  const int top_end = std::min(H, row_step);
  const int bottom_begin = std::max(top_end, H - row_step);
  // The first and last row_step rows whole: a sphere cut by the top or bottom border
  // may show fewer rows than row_step.
  for (int y = 0; y < top_end; ++y) scanned_rows_.push_back(y);
  for (int y = top_end + row_step - 1; y < bottom_begin; y += row_step) scanned_rows_.push_back(y);
  for (int y = bottom_begin; y < H; ++y) scanned_rows_.push_back(y);
  seed_blocks_.reserve(scanned_rows_.size() * nb);
}

void BlobDetector::SampleRows(const cv::Mat& image) {
  // The background and noise samples, on scanned rows about 4 sample_step apart. They
  // are read before the scan, so that the scan knows the threshold while each row is
  // in cache (ScanRows).
  const int W = image.cols, step = options_.sample_step;
  const int row_step = ScanRowStep();
  // Samples on every sample_every-th scanned row: rows about 4 sample_step apart,
  // every sample_step-th pixel (640x480, step 8: 1,200 samples; the median's standard
  // error is then a fourteenth of the noise, and the histogram updates, not the row
  // reads, were the larger cost at 4 times as many). Larger frames space the rows
  // further, for at most kMaxSamples (2048x1536: rows 96 apart; 12,288 samples took a
  // tenth of the detector's time there and a global median needs no more).
  constexpr int64_t kMaxSamples = 4096;
  const int64_t per_row = std::max(1, (W - 1 - step / 2 + step - 1) / step);
  const int64_t n_rows = static_cast<int64_t>(scanned_rows_.size());
  const int sample_every =
      static_cast<int>(std::max<int64_t>({1, (4 * step + row_step / 2) / row_step,
                                          (n_rows * per_row + kMaxSamples - 1) / kMaxSamples}));
  // Four interleaved histograms each: a run of equal background values would otherwise
  // chain every increment on the previous one's store.
  sample_histograms_.assign(8 * 256, 0);
  uint32_t* hv = sample_histograms_.data();
  uint32_t* hd = hv + 4 * 256;
  const int n_scanned = static_cast<int>(scanned_rows_.size());
  // Rows this far apart are not followed by the hardware's prefetcher: each is fetched
  // two samples ahead.
  auto sample_row = [&](int i) { return image.ptr<uint8_t>(scanned_rows_[i]); };
  for (int i = 0; i < n_scanned; i += sample_every) {
    if (i + 2 * sample_every < n_scanned) {
      const uint8_t* next = sample_row(i + 2 * sample_every);
      for (int x = 0; x < W; x += 64) __builtin_prefetch(next + x);
    }
    const uint8_t* p = sample_row(i);
    int k = 0;
    int x = step / 2;
#if defined(__SSE2__)
    if (step == 8) {
      // The default step: two samples in each 16 pixels (at 4 and 12), their values and
      // their differences to the next pixel taken from one load, for 8 samples a step
      // (scalar, each sample took about 20 instructions; the sums of the four histograms
      // do not depend on which of them a sample goes to).
      for (int x0 = 0; x0 + 64 <= W; x0 += 64, x += 64) {
        for (int q = 0; q < 4; ++q) {
          const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + x0 + 16 * q));
          const __m128i next = _mm_srli_si128(v, 1);
          const __m128i d = _mm_or_si128(_mm_subs_epu8(v, next), _mm_subs_epu8(next, v));
          uint32_t* h_v = hv + (q & 1) * 512;
          uint32_t* h_d = hd + (q & 1) * 512;
          ++h_v[_mm_extract_epi16(v, 2) & 0xFF];
          ++h_v[256 + (_mm_extract_epi16(v, 6) & 0xFF)];
          ++h_d[_mm_extract_epi16(d, 2) & 0xFF];
          ++h_d[256 + (_mm_extract_epi16(d, 6) & 0xFF)];
        }
      }
    }
#endif
    for (; x + 1 < W; x += step, k = (k + 1) & 3) {
      ++hv[k * 256 + p[x]];
      ++hd[k * 256 + std::abs(int(p[x + 1]) - int(p[x]))];
    }
  }
  diff_histogram_.resize(256);  // every bin is set below
  for (int i = 0; i < 256; ++i) {
    histogram_[i] = hv[i] + hv[256 + i] + hv[512 + i] + hv[768 + i];
    diff_histogram_[i] = hd[i] + hd[256 + i] + hd[512 + i] + hd[768 + i];
  }
}

void BlobDetector::ComputeThresholds(const cv::Mat& image) {
  const int W = image.cols, H = image.rows, step = options_.sample_step;
  const bool adaptive = options_.threshold_mode == ThresholdMode::kAdaptive;
  // The tiles were laid out by SizeForFrame.
  const int n_tiles = tiles_x_ * tiles_y_;
  tile_threshold_.assign(n_tiles, 255);
  tile_background_.assign(n_tiles, 0);

  // The sample histograms were filled by SampleRows.
  double median = 0, mad = 0, diff_median = 0;
  MedianMad(histogram_.data(), &median, &mad);
  MedianMad(diff_histogram_.data(), &diff_median, &mad);
  noise_sigma_ = 1.4826 * diff_median / std::sqrt(2.0);
  stats_.background = median;
  stats_.noise_sigma = noise_sigma_;
  const double offset = std::max(options_.auto_k_sigma * noise_sigma_, options_.min_contrast);

  auto clamp_threshold = [](double t) {
    return static_cast<uint8_t>(std::clamp(std::lround(std::floor(t)), 0L, 254L));
  };
  if (options_.threshold_mode == ThresholdMode::kFixed) {
    std::fill(tile_threshold_.begin(), tile_threshold_.end(),
              static_cast<uint8_t>(options_.fixed_threshold));
    std::fill(tile_background_.begin(), tile_background_.end(), median);
    stats_.threshold = options_.fixed_threshold;
    return;
  }
  if (!adaptive) {
    std::fill(tile_threshold_.begin(), tile_threshold_.end(), clamp_threshold(median + offset));
    std::fill(tile_background_.begin(), tile_background_.end(), median);
    stats_.threshold = median + offset;
    return;
  }
  // Adaptive: the median of each tile's sample. A marker can fill a tile and lift its
  // median; such a tile (median above the lowest of its 3x3 neighbours by more than half
  // the offset) takes that lowest neighbour's background instead. An even ramp keeps
  // each tile's own median.
  std::vector<double>& med = tile_background_;
  std::vector<uint32_t>& h = tile_histogram_;
  h.resize(256);
  for (int ty = 0; ty < tiles_y_; ++ty) {
    for (int tx = 0; tx < tiles_x_; ++tx) {
      std::fill(h.begin(), h.end(), 0);
      const int x_end = std::min(W, (tx + 1) * tile_px_), y_end = std::min(H, (ty + 1) * tile_px_);
      for (int y = ty * tile_px_ + step / 2; y < y_end; y += step) {
        const uint8_t* p = image.ptr<uint8_t>(y);
        for (int x = tx * tile_px_ + step / 2; x < x_end; x += step) ++h[p[x]];
      }
      double m = 0, d = 0;
      MedianMad(h.data(), &m, &d);
      med[ty * tiles_x_ + tx] = m;
    }
  }
  std::vector<double>& low = tile_low_;
  low.resize(n_tiles);
  for (int ty = 0; ty < tiles_y_; ++ty) {
    for (int tx = 0; tx < tiles_x_; ++tx) {
      double m = 255;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = tx + dx, y = ty + dy;
          if (x < 0 || y < 0 || x >= tiles_x_ || y >= tiles_y_) continue;
          m = std::min(m, med[y * tiles_x_ + x]);
        }
      }
      const double own = med[ty * tiles_x_ + tx];
      low[ty * tiles_x_ + tx] = own > m + 0.5 * offset ? m : own;
    }
  }
  for (int i = 0; i < n_tiles; ++i) tile_threshold_[i] = clamp_threshold(low[i] + offset);
  med.swap(low);  // tile_background_ now holds the backgrounds used
  low = med;
  std::nth_element(low.begin(), low.begin() + n_tiles / 2, low.end());
  stats_.threshold = low[n_tiles / 2] + offset;
}

void BlobDetector::ScanRows(const cv::Mat& image) {
  // The one read of the scanned rows: each 64-pixel block's maximum against its lowest
  // threshold (a vectorised reduction), and where that is above, the block's bright
  // pixels, while the row is in cache. These seed the flood of ExtractRuns; everything
  // else of the frame is read only where the flood reaches.
  const int W = image.cols, nb = blocks_per_row_, row_step = ScanRowStep();
  const int full_blocks = W / kBlock;
  // The lowest threshold over each block's 16-pixel groups, per tile row.
  block_scan_threshold_.resize(static_cast<size_t>(tiles_y_) * nb);
  for (int ty = 0; ty < tiles_y_; ++ty) {
    const uint8_t* tthr = &tile_threshold_[ty * tiles_x_];
    for (int b = 0; b < nb; ++b) {
      uint8_t t = 255;
      for (int g = 4 * b; g < std::min<int>(4 * b + 4, tile_of_group_.size()); ++g)
        t = std::min(t, tthr[tile_of_group_[g]]);
      block_scan_threshold_[static_cast<size_t>(ty) * nb + b] = t;
    }
  }
  seed_blocks_.clear();
  const int n_scanned = static_cast<int>(scanned_rows_.size());
  // The scanned rows are row_step apart, a pattern the hardware's stream prefetcher does
  // not follow: the scan asks for them itself, the scanned row about 64 KB ahead of the
  // one it reduces. Less does not cover the memory's latency on a loaded machine
  // (2048x1536, step 4, 20 frames, paired rounds against a fixed 16 KB: 0.94-0.99 of the
  // detector's time with every frame from DRAM, 0.95 cycling over the frames as the
  // benchmark does; 32 KB and 128 KB about the same as 64 KB). The first rows have nothing
  // that far behind them to ask in time, so the distance is built up by asking for two
  // rows per row until it is reached. A row's line of each block is asked for as that
  // block is reduced, not the row's 32 lines (at 2048 px) back to back: a burst fills the
  // core's miss buffers and stalls the scan's own loads (an unrolled burst measured about
  // 1.5 times slower).
  constexpr int kPrefetchBytes = 64 * 1024;
  const int prefetch_rows =
      std::max(1, kPrefetchBytes / std::max<int>(1, row_step * static_cast<int>(image.step[0])));
  const bool rows_aligned =
      reinterpret_cast<uintptr_t>(image.data) % 16 == 0 && image.step[0] % 16 == 0;
  int prefetched = 1;  // the scanned rows [0, prefetched) have been asked for
  for (int i = 0; i < n_scanned; ++i) {
    const int y = scanned_rows_[i];
    const uint8_t* p = image.ptr<uint8_t>(y);
    // Where there is nothing to ask for, the row itself, in cache by then.
    const uint8_t* next = p;
    const uint8_t* next2 = p;
    if (row_step > 1) {
      const int want = std::min(n_scanned, i + 1 + prefetch_rows);
      if (prefetched < want) next = image.ptr<uint8_t>(scanned_rows_[prefetched++]);
      if (prefetched < want) next2 = image.ptr<uint8_t>(scanned_rows_[prefetched++]);
      // Each scanned row is on a 4 KB page of its own, and a page not yet in the TLB
      // slows the row's prefetches: one line of the row twice as far ahead gets its page
      // walked first (paired rounds: 0.93-0.95 of the detector's time, from DRAM and
      // cycling alike; four times as far ahead was no better).
      if (i + 2 * prefetch_rows < n_scanned)
        __builtin_prefetch(image.ptr<uint8_t>(scanned_rows_[i + 2 * prefetch_rows]));
    }
    const uint8_t* bthr = &block_scan_threshold_[static_cast<size_t>(tile_row_of_y_[y]) * nb];
    auto scan_blocks = [&](auto threshold_of_block, auto second_row) {
      int b = 0;
#if defined(__SSE2__)
      // Aligned rows (cv::Mat's allocations and strides of a multiple of 16): two blocks a
      // compare, against the lower of their thresholds, with half the instructions a block
      // (a constant threshold's vector is made once, outside the loop).
      if (rows_aligned) {
        for (; b + 2 <= full_blocks; b += 2) {
          const __m128i t_vec = _mm_set1_epi8(
              static_cast<char>(std::min(threshold_of_block(b), threshold_of_block(b + 1))));
          __builtin_prefetch(next + b * kBlock);
          __builtin_prefetch(next + b * kBlock + kBlock);
          if constexpr (second_row) {
            __builtin_prefetch(next2 + b * kBlock);
            __builtin_prefetch(next2 + b * kBlock + kBlock);
          }
          if (!AnyAbove128Aligned(p + b * kBlock, t_vec)) continue;
          for (int k = b; k < b + 2; ++k) {
            const uint64_t m = BlockMask(image, y, k);
            if (m != 0) seed_blocks_.push_back({y, k, m});
          }
        }
      }
#endif
      for (; b < full_blocks; ++b) {
        __builtin_prefetch(next + b * kBlock);
        if constexpr (second_row) __builtin_prefetch(next2 + b * kBlock);
        if (!AnyAbove64(p + b * kBlock, threshold_of_block(b))) continue;
        const uint64_t m = BlockMask(image, y, b);
        if (m != 0) seed_blocks_.push_back({y, b, m});
      }
    };
    // One threshold for the row unless tiles split it: then the compare operand is made
    // once, outside the loop (in the loop it cost 5 of the block's 20 instructions). The
    // second row's prefetches only while the distance is built up.
    auto scan_row = [&](auto threshold_of_block) {
      if (next2 != p) {
        scan_blocks(threshold_of_block, std::true_type{});
      } else {
        scan_blocks(threshold_of_block, std::false_type{});
      }
    };
    if (tiles_x_ == 1) {
      scan_row([t = bthr[0]](int) { return t; });
    } else {
      scan_row([bthr](int b) { return bthr[b]; });
    }
    if (full_blocks < nb) {
      __builtin_prefetch(next + full_blocks * kBlock);
      __builtin_prefetch(next2 + full_blocks * kBlock);
      const uint64_t m = BlockMask(image, y, nb - 1);
      if (m != 0) seed_blocks_.push_back({y, nb - 1, m});
    }
  }
}

inline uint64_t BlobDetector::BlockMask(const cv::Mat& image, int y, int b) const {
  const int W = image.cols, x0 = b * kBlock;
  const int n = std::min(kBlock, W - x0);
  const uint8_t* p = image.ptr<uint8_t>(y) + x0;
  const uint8_t* tthr = &tile_threshold_[tile_row_of_y_[y] * tiles_x_];
  // One threshold for the row (every mode but kAdaptive): no look-up per 16 pixels.
  if (n == kBlock && tiles_x_ == 1) return BrightMask64(p, tthr[0]);
  const int32_t* group_tile = &tile_of_group_[x0 / 16];
  if (n == kBlock) {
    return static_cast<uint64_t>(BrightMask16(p, tthr[group_tile[0]])) |
           static_cast<uint64_t>(BrightMask16(p + 16, tthr[group_tile[1]])) << 16 |
           static_cast<uint64_t>(BrightMask16(p + 32, tthr[group_tile[2]])) << 32 |
           static_cast<uint64_t>(BrightMask16(p + 48, tthr[group_tile[3]])) << 48;
  }
  uint64_t m = 0;
  for (int k = 0; 16 * k < n; ++k) {
    const uint8_t t = tthr[group_tile[k]];
    const int nk = std::min(16, n - 16 * k);
    m |= static_cast<uint64_t>(nk == 16 ? BrightMask16(p + 16 * k, t)
                                        : BrightMaskTail(p + 16 * k, nk, t))
         << (16 * k);
  }
  return m;
}

void BlobDetector::ExtractRuns(const cv::Mat& image) {
  // Connected bright pixels by a flood over 64-pixel blocks (cache lines), seeded by
  // the bright blocks of the scanned rows. A block's bit mask of bright pixels says
  // where its pixels can connect: every bright block reaches the blocks above and
  // below, and sideways (and diagonally) where a bright pixel sits on its first or last
  // column. So every component with a pixel on a scanned row is found whole (8-
  // connectivity, exactly), and only the cache lines it touches, plus a rim, are read.
  const int W = image.cols, H = image.rows, nb = blocks_per_row_, words = block_words_;
  runs_.clear();
  row_begin_.resize(H + 1);
  stats_.gave_up = false;
  row_queue_.clear();
  int64_t visited = 0;  // blocks visited, seeds included
  // The flood goes a row at a time: a row's newly visited blocks are read together, and
  // their neighbours in the rows above and below and beside them are found with a few
  // word operations on the rows' bit sets (a block per bit) instead of one look-up each.
  // Up to 4096 pixels wide a row's blocks are one word: the flood compiled for that.
  auto flood = [&](auto words) {
    uint64_t* bright = spread_words_.data();   // blocks with a bright pixel
    uint64_t* left_edge = bright + words;      // ... on their first column
    uint64_t* right_edge = left_edge + words;  // ... on their last column
    uint64_t* beside = right_edge + words;     // the blocks these reach in their own row
    uint64_t* reach = beside + words;          // ... and in the rows above and below
    const uint64_t last_word_valid = nb % 64 == 0 ? ~uint64_t{0} : (uint64_t{1} << (nb % 64)) - 1;
    const int last_bit_of_last_block = (W - 1) % kBlock;
    auto clear_spread = [&] { std::fill_n(bright, 3 * words, 0); };
    auto note_mask = [&](int b, uint64_t m) {
      if (m == 0) return;
      const int w = b >> 6;
      const uint64_t bit = uint64_t{1} << (b & 63);
      bright[w] |= bit;
      if (m & 1) left_edge[w] |= bit;
      const int last = b == nb - 1 ? last_bit_of_last_block : kBlock - 1;
      if ((m >> last) & 1) right_edge[w] |= bit;
    };
    // The blocks of `blocks` not visited yet in row y: visited, pending, their lines
    // prefetched (by the time the queue comes to the row they have arrived, so the loads
    // of a blob's rim overlap instead of waiting one after the other).
    auto visit = [&](int y, const uint64_t* blocks) {
      if (y < 0 || y >= H) return;
      uint64_t* vis = &row_blocks_[static_cast<size_t>(y) * words];
      uint64_t* pend = &pending_[static_cast<size_t>(y) * words];
      const uint8_t* row = image.ptr<uint8_t>(y);
      bool queued = false, added = false;
      for (int w = 0; w < words; ++w) {
        queued |= pend[w] != 0;
        uint64_t fresh = blocks[w] & ~vis[w];
        if (fresh == 0) continue;
        added = true;
        vis[w] |= fresh;
        pend[w] |= fresh;
        // Counted in the loop over its bits: std::popcount is a library call on the
        // x86-64 baseline (no POPCNT instruction).
        for (; fresh != 0; fresh &= fresh - 1) {
          __builtin_prefetch(row + (64 * w + std::countr_zero(fresh)) * kBlock);
          ++visited;
        }
      }
      if (!added) return;
      rows_visited_[y >> 6] |= uint64_t{1} << (y & 63);
      if (!queued) row_queue_.push_back(y);
    };
    // Every bright block reaches the blocks above and below it; one with a bright pixel on
    // its first (last) column also the block to its left (right), and those above and
    // below that.
    auto spread = [&](int y) {
      for (int w = 0; w < words; ++w) {
        uint64_t s = left_edge[w] >> 1 | right_edge[w] << 1;
        if (w + 1 < words) s |= left_edge[w + 1] << 63;
        if (w > 0) s |= right_edge[w - 1] >> 63;
        if (w == words - 1) s &= last_word_valid;
        beside[w] = s;
        reach[w] = bright[w] | s;
      }
      visit(y, beside);
      visit(y - 1, reach);
      visit(y + 1, reach);
    };
    // Seeds: the bright blocks of the scanned rows (ScanRows), in row order; a row's seeds
    // spread together.
    for (size_t i = 0; i < seed_blocks_.size();) {
      const int y = seed_blocks_[i].y;
      uint64_t* vis = &row_blocks_[static_cast<size_t>(y) * words];
      clear_spread();
      bool any = false;
      for (; i < seed_blocks_.size() && seed_blocks_[i].y == y; ++i) {
        const int b = seed_blocks_[i].b;
        const uint64_t bit = uint64_t{1} << (b & 63);
        if (vis[b >> 6] & bit) continue;  // reached already from a neighbouring row's seeds
        vis[b >> 6] |= bit;
        block_mask_[static_cast<size_t>(y) * nb + b] = seed_blocks_[i].mask;
        note_mask(b, seed_blocks_[i].mask);
        ++visited;
        any = true;
      }
      if (!any) continue;
      rows_visited_[y >> 6] |= uint64_t{1} << (y & 63);
      spread(y);
    }
    // One threshold for the row (one tile across: every mode but kAdaptive, and kAdaptive
    // on frames one tile wide): a full block's mask from the row's pointer and that
    // threshold, without BlockMask's look-ups.
    const bool one_threshold = tiles_x_ == 1;
    const int full_blocks = W / kBlock;
    for (size_t head = 0; head < row_queue_.size(); ++head) {
      const int y = row_queue_[head];
      uint64_t* pend = &pending_[static_cast<size_t>(y) * words];
      const uint8_t* row = image.ptr<uint8_t>(y);
      const uint8_t t_row = tile_threshold_[tile_row_of_y_[y] * tiles_x_];
      clear_spread();
      for (int w = 0; w < words; ++w) {
        for (uint64_t blocks = std::exchange(pend[w], 0); blocks != 0; blocks &= blocks - 1) {
          const int b = 64 * w + std::countr_zero(blocks);
          const uint64_t m = one_threshold && b < full_blocks
                                 ? BrightMask64(row + b * kBlock, t_row)
                                 : BlockMask(image, y, b);
          block_mask_[static_cast<size_t>(y) * nb + b] = m;
          note_mask(b, m);
        }
      }
      spread(y);
      if (visited > options_.max_runs) {
        stats_.gave_up = true;
        break;
      }
    }
  };
  if (words == 1) {
    flood(std::integral_constant<int, 1>{});
  } else {
    flood(words);
  }
  // Runs row by row, left to right (LabelRuns relies on that order), from the masks'
  // 0->1 and 1->0 transitions: one count-trailing-zeros per run end.
  // Only the rows the flood reached (a bit each); the others get empty run ranges. The
  // visited bits are cleared for the next frame as they are read (block_mask_ needs no
  // clearing: a block's mask is written when it is visited, before it is read).
  auto extract_row = [&](int y) {
    int open = -1;  // start of the run crossing into the next block, -1 if none
    int prev = -2;  // the previous visited block of this row
    for (int w = 0; w < words; ++w) {
      uint64_t& row_word = row_blocks_[static_cast<size_t>(y) * words + w];
      uint64_t blocks = row_word;
      row_word = 0;
      while (blocks != 0) {
        const int b = 64 * w + std::countr_zero(blocks);
        blocks &= blocks - 1;
        const int x0 = b * kBlock, n = std::min(kBlock, W - x0);
        if (open >= 0 && b != prev + 1) {  // cannot happen: a run on a block's last
          runs_.push_back({open, (prev + 1) * kBlock, y});  // column visits the next
          open = -1;
        }
        prev = b;
        const uint64_t m = block_mask_[static_cast<size_t>(y) * nb + b];
        // Bit i of `before`: pixel x0 + i - 1 is bright. Bits at and beyond n are zero in
        // m, so a run reaching the row's end closes at bit n (x = W).
        const uint64_t before = (m << 1) | (open >= 0 ? 1u : 0u);
        const uint64_t starts = m & ~before;
        uint64_t events = starts | (~m & before);
        if (n < 64) events &= (uint64_t{2} << n) - 1;  // bits 0..n
        while (events != 0) {
          const int i = std::countr_zero(events);
          if ((starts >> i) & 1) {
            open = x0 + i;
          } else {
            runs_.push_back({open, x0 + i, y});
            open = -1;
          }
          events &= events - 1;
        }
      }
    }
    if (open >= 0) runs_.push_back({open, std::min(W, (prev + 1) * kBlock), y});
  };
  int next_row = 0;
  for (int w = 0; w < static_cast<int>(rows_visited_.size()) && !stats_.gave_up; ++w) {
    for (uint64_t rows = rows_visited_[w]; rows != 0 && !stats_.gave_up; rows &= rows - 1) {
      const int y = 64 * w + std::countr_zero(rows);
      std::fill(row_begin_.begin() + next_row, row_begin_.begin() + y + 1,
                static_cast<int32_t>(runs_.size()));
      next_row = y + 1;
      extract_row(y);
      if (static_cast<int>(runs_.size()) > options_.max_runs) stats_.gave_up = true;
    }
  }
  if (stats_.gave_up) {
    // The rows not extracted: their visited bits cleared here.
    for (int w = 0; w < static_cast<int>(rows_visited_.size()); ++w) {
      for (uint64_t rows = rows_visited_[w]; rows != 0; rows &= rows - 1) {
        const size_t y = 64 * w + std::countr_zero(rows);
        std::fill_n(row_blocks_.begin() + y * words, words, 0);
        std::fill_n(pending_.begin() + y * words, words, 0);
      }
    }
    std::fill(rows_visited_.begin(), rows_visited_.end(), 0);
    runs_.clear();
    std::fill(row_begin_.begin(), row_begin_.end(), 0);
    return;
  }
  std::fill(rows_visited_.begin(), rows_visited_.end(), 0);
  std::fill(row_begin_.begin() + next_row, row_begin_.end(), static_cast<int32_t>(runs_.size()));
  row_begin_[H] = static_cast<int32_t>(runs_.size());
}

void BlobDetector::LabelRuns() {
  const int n = static_cast<int>(runs_.size());
  parent_.resize(n);
  for (int i = 0; i < n; ++i) parent_[i] = i;
  // Only the rows with runs (most of a frame's have none), each against the row above.
  for (int j_next = 0; j_next < n;) {
    const int y = runs_[j_next].y;
    int j = j_next;
    const int j_end = row_begin_[y + 1];
    j_next = j_end;
    if (y == 0) continue;
    int i = row_begin_[y - 1];
    const int i_end = row_begin_[y];
    // 8-connectivity: [a.x0, a.x1) and [b.x0, b.x1) touch when a.x0 <= b.x1 and
    // b.x0 <= a.x1 (x1 exclusive, so diagonal neighbours count).
    while (i < i_end && j < j_end) {
      const Run& a = runs_[i];
      const Run& b = runs_[j];
      if (a.x1 < b.x0) {
        ++i;
        continue;
      }
      if (b.x1 < a.x0) {
        ++j;
        continue;
      }
      Union(parent_, i, j);
      if (a.x1 < b.x1) {
        ++i;
      } else {
        ++j;
      }
    }
  }
  comp_of_root_.assign(n, -1);
  comps_.clear();
  for (int k = 0; k < n; ++k) {
    const int32_t root = Find(parent_, k);
    int32_t& ci = comp_of_root_[root];
    const Run& r = runs_[k];
    if (ci < 0) {
      ci = static_cast<int32_t>(comps_.size());
      Component c;
      c.x_min = r.x0;
      c.x_max = r.x1 - 1;
      c.y_min = c.y_max = r.y;
      comps_.push_back(c);
    }
    // Exact integer sums, made doubles once per component below. The runs come row by
    // row, so a component's first run is on its top row and each run on its lowest yet.
    Component& c = comps_[ci];
    const int64_t len = r.x1 - r.x0;
    c.n_px += len;
    c.sum_x += SumX(r.x0, r.x1);
    c.sum_y += len * r.y;
    c.x_min = std::min(c.x_min, r.x0);
    c.x_max = std::max(c.x_max, r.x1 - 1);
    c.y_max = r.y;
  }
  for (Component& c : comps_) {
    c.area = static_cast<double>(c.n_px);
    c.sx = static_cast<double>(c.sum_x);
    c.sy = static_cast<double>(c.sum_y);
  }
}

// The local background's sums over its square ring (LocalBackground), a row at a time,
// so that RefineCentroid can take them in its own pass over the rows.
struct BlobDetector::BackgroundRing {
  BackgroundRing(const BlobDetector& det, const cv::Mat& image, const Eigen::Vector2d& c, double r0,
                 double r1)
      : c(c), r0(r0) {
    const int W = image.cols, H = image.rows;
    icx = static_cast<int>(std::lround(c.x()));
    icy = static_cast<int>(std::lround(c.y()));
    // Pixels with |x - cx| < r1, and those with |x - cx| >= r0 (left / right of the hole).
    x_out_lo = std::max(0, FloorToInt(c.x() - r1) + 1);
    x_out_hi = std::min(W - 1, CeilToInt(c.x() + r1) - 1);
    x_in_lo = FloorToInt(c.x() - r0);  // last pixel left of the hole
    x_in_hi = CeilToInt(c.x() + r0);   // first pixel right of it
    y_out_lo = std::max(0, FloorToInt(c.y() - r1) + 1);
    y_out_hi = std::min(H - 1, CeilToInt(c.y() + r1) - 1);
    y_in_lo = FloorToInt(c.y() - r0);
    y_in_hi = CeilToInt(c.y() + r0);
    t = det.TileThreshold(std::clamp(icx, 0, W - 1), std::clamp(icy, 0, H - 1));
    width = W;
    // The two sides of the hole are the same columns on every row beside it: their
    // pixel count and its x moments, for the rows with no pixel above t.
    auto add_side = [&](int lo, int hi) {
      if (hi < lo) return;
      side_n += hi - lo + 1;
      side_x += static_cast<int32_t>(SumX(lo - icx, hi - icx + 1));
      side_xx += static_cast<int32_t>(SumX2(lo - icx, hi - icx + 1));
    };
    add_side(x_out_lo, std::min(x_in_lo, x_out_hi));
    add_side(std::max(x_in_hi, x_out_lo), x_out_hi);
  }
  // Row y (p: its pixels) of the ring, if y is one of its rows.
  void AddRow(const uint8_t* p, int y) {
    if (y < y_out_lo || y > y_out_hi) return;
    const int dy = y - icy;
    int32_t rn = 0, rx = 0, rxx = 0, ri = 0, rix = 0;
    auto segment = [&](int lo, int hi) {
      for (int x = lo; x <= hi; ++x) {
        const int32_t m = p[x] <= t ? 1 : 0, dx = x - icx, v = m * p[x];
        rn += m;
        rx += m * dx;
        rxx += m * dx * dx;
        ri += v;
        rix += v * dx;
      }
    };
    // A row above or below the hole is taken whole. It is mostly background: where no
    // pixel is above t (no other marker), its sums are the grey moments (RowMoments,
    // vectorised) and the closed forms of the pixel counts.
    auto whole = [&](int lo, int hi) {
      const int len = hi - lo + 1;
      if (len < 16 || AnyAboveSpan(p + lo, len, static_cast<uint8_t>(t))) {
        segment(lo, hi);
        return;
      }
      const RowMomentSums ms = RowMoments(p + lo, len, lo - icx, width - lo);
      // Exact: integers far below 2^53.
      rn = len;
      rx = static_cast<int32_t>(SumX(lo - icx, hi - icx + 1));
      rxx = static_cast<int32_t>(SumX2(lo - icx, hi - icx + 1));
      ri = static_cast<int32_t>(ms.s0);
      rix = static_cast<int32_t>(ms.s1);
    };
    if (y <= y_in_lo || y >= y_in_hi) {
      whole(x_out_lo, x_out_hi);
    } else {
      // Beside the hole: a few pixels each side, almost always all background. Their grey
      // sums and maximum first; the pixel counts are the sides' own (the constructor's)
      // unless a pixel is above t, when the row is summed pixel by pixel.
      const int l0 = x_out_lo, l1 = std::min(x_in_lo, x_out_hi);
      const int h0 = std::max(x_in_hi, x_out_lo), h1 = x_out_hi;
      int32_t v_max = 0;
      auto greys = [&](int lo, int hi) {
        for (int x = lo; x <= hi; ++x) {
          const int32_t v = p[x];
          v_max = std::max(v_max, v);
          ri += v;
          rix += v * (x - icx);
        }
      };
      if (l1 - l0 == 1 && h1 - h0 == 1) {
        // Two pixels a side, which a ring two pixels wide has away from the border:
        // unrolled (the loops ran about 60 instructions a row for these four pixels).
        const int32_t a0 = p[l0], a1 = p[l1], b0 = p[h0], b1 = p[h1];
        v_max = std::max(std::max(a0, a1), std::max(b0, b1));
        ri = a0 + a1 + b0 + b1;
        rix = (a0 + a1) * (l0 - icx) + a1 + (b0 + b1) * (h0 - icx) + b1;
      } else {
        greys(l0, l1);
        greys(h0, h1);
      }
      if (v_max <= t) {
        rn = side_n;
        rx = side_x;
        rxx = side_xx;
      } else {
        ri = rix = 0;
        segment(l0, l1);
        segment(h0, h1);
      }
    }
    n += rn;
    sx += rx;
    sy += int64_t{rn} * dy;
    sxx += rxx;
    syy += int64_t{rn} * dy * dy;
    sxy += int64_t{rx} * dy;
    si += ri;
    six += rix;
    siy += int64_t{ri} * dy;
  }
  // The plane through the rows added (LocalBackground says which).
  Eigen::Vector3d Plane(const BlobDetector& det, const cv::Mat& image) const {
    const int W = image.cols, H = image.rows;
    const double r0s = r0 * r0;
    Eigen::Matrix3d ata;
    ata << double(n), double(sx), double(sy), double(sx), double(sxx), double(sxy), double(sy),
        double(sxy), double(syy);
    const Eigen::Vector3d atb{static_cast<double>(si), static_cast<double>(six),
                              static_cast<double>(siy)};
    if (n < 1) {
      const int tx = std::clamp(static_cast<int>(c.x()), 0, W - 1) / det.tile_px_;
      const int ty = std::clamp(static_cast<int>(c.y()), 0, H - 1) / det.tile_px_;
      return Eigen::Vector3d(det.tile_background_[ty * det.tiles_x_ + tx], 0, 0);
    }
    // A full ring has mean dx, dy = 0 and spread r^2 / 2 per axis; ask for a good part of it.
    const double spread = 0.25 * r0s * n;
    const Eigen::Vector3d mean_only(atb(0) / n, 0, 0);
    if (ata(1, 1) < spread || ata(2, 2) < spread) return mean_only;
    Eigen::Vector3d plane = ata.ldlt().solve(atb);
    if (!plane.allFinite()) return mean_only;
    // From the integer centre to c: b0 + gx (x - icx) + gy (y - icy).
    plane(0) += plane(1) * (c.x() - icx) + plane(2) * (c.y() - icy);
    // Keep the gradient only where it is significant against the pixel noise (chi^2 of
    // the two slopes > 16): on a flat background a fitted plane only adds noise
    // (measured: centre RMSE 0.011 instead of 0.009 px).
    const double s2 = std::max(det.noise_sigma_ * det.noise_sigma_, 0.25);
    const double chi2 = (plane(1) * plane(1) * ata(1, 1) + plane(2) * plane(2) * ata(2, 2)) / s2;
    return chi2 > 16.0 ? plane : mean_only;
  }

  Eigen::Vector2d c;
  double r0;
  int icx, icy, x_out_lo, x_out_hi, x_in_lo, x_in_hi, y_out_lo, y_out_hi, y_in_lo, y_in_hi, t;
  int width;
  // Integer sums about the integer centre (icx, icy): exact, and a reduction the
  // compiler vectorises.
  int64_t n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, si = 0, six = 0, siy = 0;
  int32_t side_n = 0, side_x = 0, side_xx = 0;  // the hole's sides on one row
};

Eigen::Vector3d BlobDetector::LocalBackground(const cv::Mat& image, const Eigen::Vector2d& c,
                                              double r0, double r1) const {
  // Least-squares plane b0 + gx (x - cx) + gy (y - cy) through the square ring
  // r0 <= max(|x - cx|, |y - cy|) < r1 (outside the centroid's disc window of radius
  // r0), leaving out pixels above the threshold (other markers): a background gradient
  // under the blob would otherwise pull the centroid towards its bright side. A constant
  // if the ring is too one-sided for a plane (the border), the tile background if it is
  // empty. Square rather than round: fixed segments per row, no square roots, integer
  // sums (about 30 % of the detector's time went here with the round ring).
  BackgroundRing ring(*this, image, c, r0, r1);
  for (int y = ring.y_out_lo; y <= ring.y_out_hi; ++y) ring.AddRow(image.ptr<uint8_t>(y), y);
  return ring.Plane(*this, image);
}

namespace {

// The window's sums over its rows, relative to the integer centre: the grey moments
// (i0 = sum v, i1 = sum v x, i2 = sum v x^2, and i0 and i1 times y, i0 times y^2) and the
// pixels' own (n = count, x = sum x, xy = sum x y, ...), all exact integers (SumX ...).
struct WindowSums {
  int64_t i0 = 0, i1 = 0, i2 = 0, i0y = 0, i0yy = 0, i1y = 0;
  int64_t n = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0, xxx = 0, xxy = 0, xyy = 0, yyy = 0;
  // Pixels a..b (x from the centre) on the row y from the centre.
  void AddRow(const RowMomentSums& ms, int a, int b, int ry) {
    const int64_t rn = b - a + 1, r1 = SumX(a, b + 1), r2 = SumX2(a, b + 1);
    const int64_t r3 = SumX3(a, b + 1), y1 = ry, y2 = y1 * y1;
    i0 += ms.s0;
    i1 += ms.s1;
    i2 += ms.s2;
    i0y += ms.s0 * y1;
    i0yy += ms.s0 * y2;
    i1y += ms.s1 * y1;
    n += rn;
    x += r1;
    y += rn * y1;
    xx += r2;
    xy += r1 * y1;
    yy += rn * y2;
    xxx += r3;
    xxy += r2 * y1;
    xyy += r1 * y2;
    yyy += rn * y2 * y1;
  }
};

}  // namespace

BlobDetector::Refined BlobDetector::RefineCentroid(const cv::Mat& image,
                                                   const Component& comp) const {
  const int W = image.cols, H = image.rows;
  Refined out;
  Eigen::Vector2d c(comp.sx / comp.area, comp.sy / comp.area);
  double r = std::sqrt(comp.area / std::numbers::pi) + 0.5;
  double cov_xx = 0, cov_yy = 0, cov_xy = 0;
  // Background plane and core level once, around the threshold centroid: the
  // refinement moves the centre by a fraction of a pixel, which changes neither.
  const double rw0 = r + options_.window_margin_px;  // the first window's radius
  BackgroundRing ring(*this, image, c, rw0, rw0 + 2.0);
  const Eigen::Vector2d c_bg = c;
  const bool clamp = options_.saturation_fraction > 0;
  // Core level: mean of the inner half of the blob.
  double core_sum = 0;
  int core_n = 0;
  const double rc = std::max(1.0, 0.5 * r);
  const int core_lo = std::max(0, CeilToInt(c.y() - rc));
  const int core_hi = std::min(H - 1, FloorToInt(c.y() + rc));
  // A disc's half-width on row y, and the pixels of the row within it.
  auto half_of = [&](int y, double rad) {
    const double dy = y - c.y();
    return std::sqrt(std::max(0.0, rad * rad - dy * dy));
  };
  auto columns_within = [&](double half, int* x_lo, int* x_hi) {
    *x_lo = std::max(0, CeilToInt(c.x() - half));
    *x_hi = std::min(W - 1, FloorToInt(c.x() + half));
  };
  auto add_core_row = [&](const uint8_t* p, double half) {
    int x_lo, x_hi;
    columns_within(half, &x_lo, &x_hi);
    if (x_hi < x_lo) return;
    core_sum += static_cast<double>(RowSum(p + x_lo, x_hi - x_lo + 1, W - x_lo));
    core_n += x_hi - x_lo + 1;
  };
  // The disc window of radius r + window_margin_px about c: each row's integer moments
  // of the grey levels (row_moments.h) and of its pixels' positions, with coordinates
  // relative to the integer centre (cx, cy), summed over the rows exactly in integers.
  // The background plane is taken off afterwards from these sums (it is linear in them),
  // so the rows are read once, before the plane is known.
  WindowSums sums;
  int cx = 0, cy = 0;
  // Row y of the window, given its half-width on that row.
  auto add_window_row = [&](const uint8_t* p, int y, double half) {
    int x_lo, x_hi;
    columns_within(half, &x_lo, &x_hi);
    if (x_hi < x_lo) return;
    sums.AddRow(RowMoments(p + x_lo, x_hi - x_lo + 1, x_lo - cx, W - x_lo), x_lo - cx, x_hi - cx,
                y - cy);
  };
  auto window_rows_of = [&](double rw, int* y_lo, int* y_hi) {
    cx = static_cast<int>(std::lround(c.x()));
    cy = static_cast<int>(std::lround(c.y()));
    out.window_clipped =
        c.x() - rw < -0.5 || c.y() - rw < -0.5 || c.x() + rw > W - 0.5 || c.y() + rw > H - 0.5;
    *y_lo = std::max(0, CeilToInt(c.y() - rw));
    *y_hi = std::min(H - 1, FloorToInt(c.y() + rw));
  };
  // The ring and the core in one pass over the rows (the ring's square holds the core);
  // without clamping (the default) the first window's rows too, which need neither the
  // plane nor the core level until they are summed.
  int lo = std::min(ring.y_out_lo, core_lo), hi = std::max(ring.y_out_hi, core_hi);
  int first_lo = 0, first_hi = -1;  // the first window's rows, when read in this pass
  if (!clamp) {
    window_rows_of(rw0, &first_lo, &first_hi);
    lo = std::min(lo, first_lo);
    hi = std::max(hi, first_hi);
  }
  // The core's and the first window's half-widths on their rows first, in loops of their
  // own: in the row loop each square root's latency held up its row's loads (paired
  // rounds: 0.94-0.95 of the detector's time). Up to kTableRows rows; taller blobs take
  // them in the row loop.
  constexpr int kTableRows = 128;
  double core_half[kTableRows], window_half[kTableRows];
  const bool table = core_hi - core_lo < kTableRows && first_hi - first_lo < kTableRows;
  if (table) {
    for (int y = core_lo; y <= core_hi; ++y) core_half[y - core_lo] = half_of(y, rc);
    for (int y = first_lo; y <= first_hi; ++y) window_half[y - first_lo] = half_of(y, rw0);
  }
  for (int y = lo; y <= hi; ++y) {
    const uint8_t* p = image.ptr<uint8_t>(y);
    ring.AddRow(p, y);
    if (y >= core_lo && y <= core_hi)
      add_core_row(p, table ? core_half[y - core_lo] : half_of(y, rc));
    if (y >= first_lo && y <= first_hi)
      add_window_row(p, y, table ? window_half[y - first_lo] : half_of(y, rw0));
  }
  const Eigen::Vector3d plane = ring.Plane(*this, image);
  const double b = plane(0);
  const double core = core_n > 0 ? core_sum / core_n : b + options_.min_contrast;
  const double contrast = std::max(core - b, 1.0);
  const float sat = clamp ? static_cast<float>(options_.saturation_fraction * contrast) : 1e30f;
  const double unit = clamp ? sat : contrast;
  for (int it = 0; it < options_.centroid_iterations; ++it) {
    const double rw = r + options_.window_margin_px;
    int y_lo = 0, y_hi = -1;
    if (it > 0 || clamp) {
      window_rows_of(rw, &y_lo, &y_hi);
      sums = WindowSums();
    }
    double s0 = 0, s1x = 0, s1y = 0, s2xx = 0, s2yy = 0, s2xy = 0;
    // Background plane in the integer-centred frame: b(x, y) = b_row + gx * (x - cx).
    const float gx = static_cast<float>(plane(1));
    auto accumulate = [&](int y, double w0, double w1, double w2) {
      const double ry = y - cy;
      s0 += w0;
      s1x += w1;
      s1y += w0 * ry;
      s2xx += w2;
      s2yy += w0 * ry * ry;
      s2xy += w1 * ry;
    };
    auto background_at = [&](int y) {
      return static_cast<float>(plane(0) + plane(1) * (cx - c_bg.x()) + plane(2) * (y - c_bg.y()));
    };
    if (clamp) {
      for (int y = y_lo; y <= y_hi; ++y) {
        int x_lo, x_hi;
        columns_within(half_of(y, rw), &x_lo, &x_hi);
        const uint8_t* p = image.ptr<uint8_t>(y);
        const float bf = background_at(y);
        float f0 = 0, f1 = 0, f2 = 0;
        for (int x = x_lo; x <= x_hi; ++x) {
          const float fx = static_cast<float>(x - cx);
          const float w = std::min(static_cast<float>(p[x]) - bf - gx * fx, sat);
          f0 += w;
          f1 += w * fx;
          f2 += w * fx * fx;
        }
        accumulate(y, f0, f1, f2);
      }
    } else {
      if (it > 0)
        for (int y = y_lo; y <= y_hi; ++y) add_window_row(image.ptr<uint8_t>(y), y, half_of(y, rw));
      // b(x, y) = b_c + gx (x - cx) + gy (y - cy) with b_c the plane at the integer centre.
      const double b_c = plane(0) + plane(1) * (cx - c_bg.x()) + plane(2) * (cy - c_bg.y());
      const double gy = plane(2), gxd = plane(1);
      const WindowSums& w = sums;
      auto d = [](int64_t v) { return static_cast<double>(v); };
      s0 = d(w.i0) - b_c * d(w.n) - gxd * d(w.x) - gy * d(w.y);
      s1x = d(w.i1) - b_c * d(w.x) - gxd * d(w.xx) - gy * d(w.xy);
      s1y = d(w.i0y) - b_c * d(w.y) - gxd * d(w.xy) - gy * d(w.yy);
      s2xx = d(w.i2) - b_c * d(w.xx) - gxd * d(w.xxx) - gy * d(w.xxy);
      s2yy = d(w.i0yy) - b_c * d(w.yy) - gxd * d(w.xyy) - gy * d(w.yyy);
      s2xy = d(w.i1y) - b_c * d(w.xy) - gxd * d(w.xxy) - gy * d(w.xyy);
    }
    if (s0 <= 0) return out;
    const double mx = s1x / s0, my = s1y / s0;
    c = Eigen::Vector2d(cx + mx, cy + my);
    cov_xx = s2xx / s0 - mx * mx;
    cov_yy = s2yy / s0 - my * my;
    cov_xy = s2xy / s0 - mx * my;
    r = std::sqrt(s0 / unit / std::numbers::pi);
    out.contrast = contrast;
  }
  // Roundness from the eigenvalues of the weighted covariance.
  const double tr = cov_xx + cov_yy;
  const double det = cov_xx * cov_yy - cov_xy * cov_xy;
  const double disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  const double l1 = 0.5 * tr + disc, l2 = std::max(0.0, 0.5 * tr - disc);
  if (l1 <= 0) return out;
  out.center = c;
  out.radius = r;
  out.roundness = std::sqrt(l2 / l1);
  out.minor_radius = 2.0 * std::sqrt(l2);  // a disc of radius r has variance r^2 / 4
  out.ok = std::isfinite(c.x()) && std::isfinite(c.y()) && std::isfinite(r);
  return out;
}

bool BlobDetector::RefineEdgeEllipse(const cv::Mat& image, const Component& comp,
                                     Refined* r) const {
  // Rays start at the binary (thresholded) blob's centroid with its equivalent radius:
  // unlike the intensity centroid they do not lean towards a lit side. Each ray finds
  // the crossing of its own half level, halfway between the background and the grey
  // 1.5 px inside the edge on that ray, so uneven shading around the rim (a lit ball,
  // limb darkening) does not move the edge points.
  Eigen::Vector2d c0(comp.sx / comp.area, comp.sy / comp.area);
  double r0 = std::sqrt(comp.area / std::numbers::pi);
  const Eigen::Vector2d c_start = c0;
  std::optional<Ellipse> e;
  for (int pass = 0; pass < std::max(1, options_.edge_passes); ++pass) {
    if (pass > 0) {
      c0 = e->center;
      r0 = std::sqrt(e->semi_major * e->semi_minor);
    }
    const double rw = r0 + options_.window_margin_px;
    const double b = LocalBackground(image, c0, rw, rw + 2.0)(0);
    const int n_rays = std::clamp(static_cast<int>(2 * std::numbers::pi * r0), 12, 128);
    edge_points_.clear();
    const double step = 0.25;
    const double rho_in = std::max(0.5, r0 - 1.5);
    for (int k = 0; k < n_rays; ++k) {
      const double th = 2 * std::numbers::pi * k / n_rays;
      const Eigen::Vector2d dir(std::cos(th), std::sin(th));
      bool inside = true;
      const Eigen::Vector2d pin = c0 + rho_in * dir;
      const double v_in = Bilinear(image, pin.x(), pin.y(), &inside);
      if (!inside || v_in - b < 0.5 * options_.min_contrast) continue;
      const double level = b + options_.edge_level * (v_in - b);
      double prev_v = -1, prev_rho = 0;
      for (double rho = r0 + 2.5; rho >= rho_in; rho -= step) {
        const Eigen::Vector2d p = c0 + rho * dir;
        const double v = Bilinear(image, p.x(), p.y(), &inside);
        if (!inside) break;
        if (prev_v >= 0 && prev_v < level && v >= level) {
          const double t = (level - prev_v) / (v - prev_v);
          edge_points_.push_back(c0 + (prev_rho + t * (rho - prev_rho)) * dir);
          break;
        }
        prev_v = v;
        prev_rho = rho;
      }
    }
    if (static_cast<int>(edge_points_.size()) < std::max(6, n_rays * 3 / 4)) return false;
    e = FitEllipse(edge_points_);
    if (!e) return false;
    if ((e->center - c_start).norm() > 1.5) return false;
  }
  // The points' scatter about the ellipse (taken as the circle of its mean radius: the
  // blob is round here), over sqrt(n / 2): a centre's standard error per axis.
  const double rm = std::sqrt(e->semi_major * e->semi_minor);
  double ss = 0;
  for (const Eigen::Vector2d& p : edge_points_) {
    const double d = (p - e->center).norm() - rm;
    ss += d * d;
  }
  const double n = static_cast<double>(edge_points_.size());
  r->center_se = std::sqrt(ss / std::max(1.0, n - 3.0)) * std::sqrt(2.0 / n);
  r->center = e->center;
  r->radius = rm - edge_radius_offset_px_;
  r->roundness = e->semi_minor / e->semi_major;
  return true;
}

bool BlobDetector::RefineShadedSphere(const cv::Mat& image, Refined* r) const {
  // A least-squares fit of the image of a matte sphere under one distant light to the
  // pixels around the blob (Gauss-Newton with Levenberg damping). The silhouette is the
  // ellipse |w| = 1, w = M (x - c), M symmetric (5 parameters: the centre and the shape);
  // inside it the surface normal is (w, sqrt(1 - |w|^2)) in the ellipse's frame and the
  // grey is Lambert's a + max(0, p wx + q wy + s wz) (4 parameters: the ambient level and
  // the light times the albedo); outside it the background plane plus a fitted offset. A
  // pixel near the edge is the mean of k x k sub-pixels, each covering the ellipse by the
  // share of its own width that lies inside (a box across the edge), so the model is
  // continuous in the centre, and the steep rise of the shading just inside the limb on the
  // lit side (wz ~ sqrt(depth)) is integrated over the rim instead of being read off at
  // one level as the edge fit does. Seeded by the edge fit's ellipse; the shading starts
  // as a lit dome (every term active) and settles in the first pass.
  const int W = image.cols, H = image.rows;
  Eigen::Vector2d c = r->center;
  const double r_start = r->radius;
  if (!(r_start > 1)) return false;
  const double rw = r_start + 2.5;
  const Eigen::Vector3d plane = LocalBackground(image, c, rw, rw + 2.0);
  const Eigen::Vector2d c_bg = c;
  const int x_lo = CeilToInt(c.x() - rw), x_hi = FloorToInt(c.x() + rw);
  const int y_lo = CeilToInt(c.y() - rw), y_hi = FloorToInt(c.y() + rw);
  if (x_lo < 0 || y_lo < 0 || x_hi >= W || y_hi >= H) return false;
  constexpr int kSub = 2;
  constexpr double kH = 1.0 / kSub;  // the sub-pixels' width
  constexpr int kN = 10;             // cx, cy, m11, m12, m22, background offset, a, p, q, s
  using Vec = Eigen::Matrix<double, kN, 1>;
  using Mat = Eigen::Matrix<double, kN, kN>;
  Vec th;
  th << c.x(), c.y(), 1 / r_start, 0, 1 / r_start, 0, 0, 0, 0, 0;
  {
    double sum = 0;
    int n = 0;
    const double rc = 0.7 * r_start;
    for (int y = y_lo; y <= y_hi; ++y) {
      const uint8_t* p = image.ptr<uint8_t>(y);
      for (int x = x_lo; x <= x_hi; ++x) {
        if ((x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y()) < rc * rc) {
          sum += p[x];
          ++n;
        }
      }
    }
    if (n == 0) return false;
    // a at the background, s so that the mean of s wz (2/3 s over a disc) is the mean
    // contrast: lit everywhere, so the first pass fits all four shading terms.
    th(6) = plane(0);
    th(9) = 1.5 * std::max(sum / n - plane(0), 1.0);
  }
  const double rw2 = rw * rw;
  double lambda = 1e-3;
  double prev_cost = -1;
  const int iterations = options_.shading_fit_iterations;
  for (int it = 0; it < iterations; ++it) {
    const double m11 = th(2), m12 = th(3), m22 = th(4);
    const double det = m11 * m22 - m12 * m12;
    if (!(det > 0) || !(m11 > 0)) return false;
    const double rm = 1 / std::sqrt(det);  // mean radius, px: sub-pixel coverage scale
    const double a = th(6), pl = th(7), ql = th(8), sl = th(9);
    Mat jtj = Mat::Zero();
    Vec jtr = Vec::Zero();
    double cost = 0;
    for (int y = y_lo; y <= y_hi; ++y) {
      const uint8_t* row = image.ptr<uint8_t>(y);
      for (int x = x_lo; x <= x_hi; ++x) {
        const double ex0 = x - th(0), ey0 = y - th(1);
        if ((x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y()) > rw2) continue;
        const double bg = plane(0) + plane(1) * (x - c_bg.x()) + plane(2) * (y - c_bg.y()) + th(5);
        const double wx0 = m11 * ex0 + m12 * ey0, wy0 = m12 * ex0 + m22 * ey0;
        const double depth = rm * (1 - std::sqrt(wx0 * wx0 + wy0 * wy0));  // px inside
        if (depth < -1.0) {  // a pixel's corner lies 0.71 px from its centre
          // Background only: its one non-zero derivative is the offset's.
          const double res = row[x] - bg;
          cost += res * res;
          jtj(5, 5) += 1;
          jtr(5) += res;
          continue;
        }
        Vec j;
        double model;
        {
          // Sub-pixels: k x k within a pixel of the edge, one deeper in (measured: 2 x 2
          // there, or 3 x 3 or 4 x 4 at the edge, change the bias by under 0.001 px).
          const int ns = depth < 1.0 ? kSub : 1;
          const double inv = 1.0 / (ns * ns);
          double sum_cov = 0, sum_val = 0;
          double dwx = 0, dwy = 0;  // d(pixel)/dw, summed over sub-pixels (w per sub-pixel)
          double dm11 = 0, dm12 = 0, dm22 = 0;
          double ja = 0, jp = 0, jq = 0, js = 0;
          for (int sy = 0; sy < ns; ++sy) {
            const double ey = ns == 1 ? ey0 : ey0 + (sy + 0.5) / ns - 0.5;
            for (int sx = 0; sx < ns; ++sx) {
              const double ex = ns == 1 ? ex0 : ex0 + (sx + 0.5) / ns - 0.5;
              const double wx = m11 * ex + m12 * ey, wy = m12 * ex + m22 * ey;
              const double rho2 = wx * wx + wy * wy;
              const double rho = std::sqrt(rho2);
              double cov = 1, dcov = 0;  // dcov: d cov / d rho
              if (ns == kSub) {
                const double t = ns * rm * (1 - rho) + 0.5;
                if (t <= 0) continue;
                if (t < 1) {
                  cov = t;
                  dcov = -ns * rm;
                }
              }
              double z;
              const double tc = rm * (1 - rho);  // the sub-pixel's centre, px inside the limb
              if (ns == kSub && tc < 2 * kH) {
                // Near the limb wz rises like sqrt(2 t / r) with the depth t: the mean over
                // the sub-pixel's covered part [t0, t1], not the value at its centre (which
                // on a straddling sub-pixel lies outside, wz = 0: the model's rim would be
                // too dark on the lit side and its edge pulled outwards, the centre towards
                // the light). The last factor is the next term of the exact form.
                const double t1 = tc + 0.5 * kH, t0 = std::max(0.0, tc - 0.5 * kH);
                z = (2.0 / 3.0) * (t1 * std::sqrt(t1) - t0 * std::sqrt(t0)) / (t1 - t0) *
                    std::sqrt(2 / rm * std::max(0.0, 1 - 0.5 * std::max(tc, 0.0) / rm));
              } else {
                const double z2 = 1 - rho2;
                z = z2 > 0 ? std::sqrt(z2) : 0;
              }
              const double l = pl * wx + ql * wy + sl * z;
              const bool lit = l > 0;
              const double val = a + (lit ? l : 0) - bg;
              sum_cov += cov;
              sum_val += cov * val;
              ja += cov;
              if (lit) {
                jp += cov * wx;
                jq += cov * wy;
                js += cov * z;
              }
              // d(cov * val)/dw: the coverage's change at the edge, the shading's slope
              // (dz/dw = -w / z, bounded where z -> 0 at the limb).
              double gx = 0, gy = 0;
              if (dcov != 0 && rho > 0) {
                gx += dcov * val * wx / rho;
                gy += dcov * val * wy / rho;
              }
              if (lit) {
                const double zc = std::max(z, 0.1);
                gx += cov * (pl - sl * wx / zc);
                gy += cov * (ql - sl * wy / zc);
              }
              dwx += gx;
              dwy += gy;
              dm11 += gx * ex;
              dm12 += gx * ey + gy * ex;
              dm22 += gy * ey;
            }
          }
          model = bg + inv * sum_val;
          // w = M (x - c): dw/dcx = -(m11, m12), dw/dcy = -(m12, m22).
          j(0) = -inv * (dwx * m11 + dwy * m12);
          j(1) = -inv * (dwx * m12 + dwy * m22);
          j(2) = inv * dm11;
          j(3) = inv * dm12;
          j(4) = inv * dm22;
          j(5) = 1 - inv * sum_cov;
          j(6) = inv * ja;
          j(7) = inv * jp;
          j(8) = inv * jq;
          j(9) = inv * js;
        }
        const double res = row[x] - model;
        cost += res * res;
        for (int k = 0; k < kN; ++k) {
          for (int l = 0; l <= k; ++l) jtj(k, l) += j(k) * j(l);
        }
        jtr += j * res;
      }
    }
    if (prev_cost >= 0 && cost > prev_cost) lambda *= 10;
    prev_cost = cost;
    Mat full = jtj.selfadjointView<Eigen::Lower>();
    for (int i = 0; i < kN; ++i) full(i, i) = full(i, i) * (1 + lambda) + 1e-9;
    const Vec step = full.ldlt().solve(jtr);
    if (!step.allFinite()) return false;
    th += step;
    if (step.head<2>().norm() < 1e-3) break;
  }
  const Eigen::Vector2d center(th(0), th(1));
  const double m11 = th(2), m12 = th(3), m22 = th(4);
  const double det = m11 * m22 - m12 * m12;
  if (!center.allFinite() || !(det > 0) || !(m11 > 0)) return false;
  const double radius = 1 / std::sqrt(det);
  if ((center - c).norm() > 1.0 || std::abs(radius - r_start) > 0.25 * r_start + 1) return false;
  const double tr = m11 + m22, disc = std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
  r->center = center;
  r->radius = radius;
  r->roundness = (0.5 * tr - disc) / (0.5 * tr + disc);
  return true;
}

void BlobDetector::Detect(const cv::Mat& image, std::vector<Detection>* detections) {
  OCELLI_CHECK_MSG(image.type() == CV_8UC1,
                   "BlobDetector wants CV_8UC1, got type " << image.type());
  OCELLI_CHECK(detections != nullptr);
  detections->clear();
  stats_ = BlobDetectorStats();
  if (image.empty()) return;
  const int W = image.cols, H = image.rows;
  if (runs_.capacity() == 0) {
    // Sized once for a busy frame (8 runs per row), so ordinary frames never grow them.
    const size_t n = std::min<size_t>(options_.max_runs + 1, 8 * static_cast<size_t>(H) + 1024);
    runs_.reserve(n);
    parent_.reserve(n);
    comp_of_root_.reserve(n);
    comps_.reserve(1024);
    edge_points_.reserve(256);
  }
  SizeForFrame(W, H);
  SampleRows(image);
  ComputeThresholds(image);
  ScanRows(image);
  ExtractRuns(image);
  stats_.num_runs = static_cast<int>(runs_.size());
  if (stats_.gave_up) return;
  LabelRuns();
  stats_.num_components = static_cast<int>(comps_.size());

  const double pi = std::numbers::pi;
  const double area_min = 0.5 * pi * options_.min_radius_px * options_.min_radius_px;
  const double area_max = 4.0 * pi * options_.max_radius_px * options_.max_radius_px;
  const double noise = std::max(noise_sigma_, 0.5);
  // The square a blob's refinement reads (its background ring reaches about 4.5 px past
  // the blob's edge, into cache lines the flood never touched): fetched one blob ahead,
  // its lines arrive while the blob before is refined.
  auto prefetch_surroundings = [&](const Component& c) {
    const int x0 = std::max(0, c.x_min - 6) & ~(kBlock - 1), x1 = std::min(W - 1, c.x_max + 6);
    for (int y = std::max(0, c.y_min - 6); y <= std::min(H - 1, c.y_max + 6); ++y) {
      const uint8_t* row = image.ptr<uint8_t>(y);
      for (int x = x0; x <= x1; x += kBlock) __builtin_prefetch(row + x);
    }
  };
  if (!comps_.empty()) prefetch_surroundings(comps_[0]);
  for (size_t k = 0; k < comps_.size(); ++k) {
    const Component& comp = comps_[k];
    if (k + 1 < comps_.size()) prefetch_surroundings(comps_[k + 1]);
    if (comp.area < area_min || comp.area > area_max) {
      ++stats_.num_rejected;
      continue;
    }
    Refined ref = RefineCentroid(image, comp);
    if (!ref.ok) {
      ++stats_.num_rejected;
      continue;
    }
    const bool round = ref.roundness >= options_.min_roundness;
    bool ellipse = options_.center_method == BlobCenterMethod::kEdgeEllipseFit;
    bool edge_fitted = false;  // ref already holds the edge fit's result
    if (options_.center_method == BlobCenterMethod::kAuto) {
      const Eigen::Vector2d area_centroid(comp.sx / comp.area, comp.sy / comp.area);
      const double lean = (ref.center - area_centroid).norm();
      // The pixelation lean of an even disc falls as 1 / sqrt(r) (its rim's ~2 pi r
      // pixels each err by a fraction of a pixel), a lit ball's grows with r: a constant
      // floor sat on the lit balls' lean at a radius of 4 px and missed some.
      const double pixelation = options_.auto_lean_px * std::sqrt(3.0 / std::max(ref.radius, 0.5));
      const double allowed = std::max(pixelation, options_.auto_lean_fraction * ref.radius);
      ellipse = lean > allowed;
      // Where the pixelation floor rules (small blobs) a lit ball's thresholded area leans
      // with its weighted centroid, and its lean can fall below the floor (0.18 px at a
      // radius of 3.6 px): within a factor of two of it, the edge fit decides, as a lit
      // ball if its centre lies more than six of its standard errors from the weighted
      // centroid (even discs of 4.3 px: 1.6; lit balls of 3.6-4.3 px: 14-17).
      if (round && !ellipse && allowed == pixelation && lean > 0.5 * allowed) {
        Refined edge = ref;
        if (RefineEdgeEllipse(image, comp, &edge) &&
            (edge.center - ref.center).norm() > 6.0 * edge.center_se) {
          ref = edge;
          ellipse = edge_fitted = true;
        }
      }
    }
    if (round && ellipse) {
      // Each keeps the previous centre if its fit fails.
      if ((edge_fitted || RefineEdgeEllipse(image, comp, &ref)) &&
          options_.center_method == BlobCenterMethod::kAuto && options_.shading_fit_iterations > 0)
        RefineShadedSphere(image, &ref);
    }
    const bool touches_border =
        comp.x_min == 0 || comp.y_min == 0 || comp.x_max == W - 1 || comp.y_max == H - 1;
    // The anti-aliased rim reaches about one pixel beyond the blob's radius.
    const double reach = ref.radius + 1.0;
    const bool clipped = touches_border || ref.center.x() - reach < -0.5 ||
                         ref.center.y() - reach < -0.5 || ref.center.x() + reach > W - 0.5 ||
                         ref.center.y() + reach > H - 0.5;
    bool merged = false;
    if (!round) {
      const double minor_area = pi * ref.minor_radius * ref.minor_radius;
      if (comp.area >= options_.merged_min_area_factor * minor_area &&
          ref.minor_radius >= options_.min_radius_px &&
          ref.minor_radius <= options_.max_radius_px) {
        merged = true;
      } else if (!clipped) {
        ++stats_.num_rejected;
        continue;
      }
    }
    if (!merged && (ref.radius < options_.min_radius_px || ref.radius > options_.max_radius_px)) {
      if (!(clipped && ref.radius < options_.max_radius_px)) {
        ++stats_.num_rejected;
        continue;
      }
    }
    if ((clipped && !options_.report_clipped) || (merged && !options_.report_merged)) continue;
    Detection d;
    d.uv_px = ref.center;
    d.radius_px = ref.radius;
    const double q_round = std::clamp(
        (ref.roundness - options_.min_roundness) / (1.0 - options_.min_roundness + 1e-12), 0.0,
        1.0);
    const double q_contrast = ref.contrast / (ref.contrast + 10.0 * noise);
    d.score = merged ? 0.25 * q_contrast : (0.5 + 0.5 * q_round) * q_contrast;
    if (clipped) d.score *= 0.5;
    d.clipped = clipped;
    d.merged = merged;
    detections->push_back(d);
    if (static_cast<int>(detections->size()) >= options_.max_detections) break;
  }
}

std::string_view ThresholdModeName(ThresholdMode m) {
  switch (m) {
    case ThresholdMode::kFixed:
      return "fixed";
    case ThresholdMode::kAuto:
      return "auto";
    case ThresholdMode::kAdaptive:
      return "adaptive";
  }
  return "?";
}

bool ThresholdModeFromName(std::string_view name, ThresholdMode* m) {
  for (ThresholdMode t : {ThresholdMode::kFixed, ThresholdMode::kAuto, ThresholdMode::kAdaptive}) {
    if (name == ThresholdModeName(t)) {
      *m = t;
      return true;
    }
  }
  return false;
}

std::string_view BlobCenterMethodName(BlobCenterMethod m) {
  switch (m) {
    case BlobCenterMethod::kWeightedCentroid:
      return "centroid";
    case BlobCenterMethod::kEdgeEllipseFit:
      return "ellipse";
    case BlobCenterMethod::kAuto:
      return "auto";
  }
  return "?";
}

bool BlobCenterMethodFromName(std::string_view name, BlobCenterMethod* m) {
  for (BlobCenterMethod t : {BlobCenterMethod::kWeightedCentroid, BlobCenterMethod::kEdgeEllipseFit,
                             BlobCenterMethod::kAuto}) {
    if (name == BlobCenterMethodName(t)) {
      *m = t;
      return true;
    }
  }
  return false;
}

}  // namespace ocelli
