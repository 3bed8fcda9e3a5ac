#include "ocelli/sim/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include "ocelli/util/check.h"

namespace ocelli {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Undistorted normalised coordinates (x/z, y/z) of the pixel corners u = i - 0.5,
// v = j - 0.5, i in [0, W], j in [0, H]: one CamFromImg per corner, computed once per
// camera so that the (iterative, for opencv) undistortion is not paid per supersample.
struct RayTable {
  int width = 0;
  int height = 0;
  std::vector<Eigen::Vector2d> xy;  // (width + 1) * (height + 1), row-major
  const Eigen::Vector2d& At(int i, int j) const { return xy[j * (width + 1) + i]; }
};

std::shared_ptr<const RayTable> BuildRayTable(const Camera& cam) {
  auto table = std::make_shared<RayTable>();
  table->width = cam.width;
  table->height = cam.height;
  table->xy.resize(static_cast<size_t>(cam.width + 1) * (cam.height + 1));
  for (int j = 0; j <= cam.height; ++j) {
    for (int i = 0; i <= cam.width; ++i) {
      table->xy[j * (cam.width + 1) + i] = cam.CamFromImg(Eigen::Vector2d(i - 0.5, j - 0.5));
    }
  }
  return table;
}

// Tables are keyed by the intrinsics (model, size, parameters), not the pose, so a moving
// camera or many rigs with the same lens share one table.
std::shared_ptr<const RayTable> GetRayTable(const Camera& cam) {
  static std::mutex mutex;
  static std::map<std::vector<double>, std::shared_ptr<const RayTable>> cache;
  std::vector<double> key = {static_cast<double>(cam.model_id), static_cast<double>(cam.width),
                             static_cast<double>(cam.height)};
  key.insert(key.end(), cam.params.begin(), cam.params.end());
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(key);
    if (it != cache.end()) return it->second;
  }
  std::shared_ptr<const RayTable> table = BuildRayTable(cam);
  std::lock_guard<std::mutex> lock(mutex);
  if (cache.size() >= 64) cache.clear();  // bounded: rigs have a handful of lenses
  cache.emplace(key, table);
  return table;
}

void CheckCamera(const Camera& cam) {
  const std::string err = cam.Validate();
  OCELLI_CHECK_MSG(err.empty(), "camera " << cam.camera_id << ": " << err);
  OCELLI_CHECK_GT(cam.width, 0);
  OCELLI_CHECK_GT(cam.height, 0);
}

void CheckOptions(const RenderOptions& opts) {
  const std::string err = opts.Validate();
  OCELLI_CHECK_MSG(err.empty(), err);
}

// A primitive in camera coordinates, for one time slice.
struct Prim {
  enum Kind { kMarker, kOccluderSphere, kOccluderBox } kind = kMarker;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();  // centre in camera frame
  double r = 0;                                 // sphere radius
  Eigen::Matrix3d box_from_cam = Eigen::Matrix3d::Identity();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
};

// Ray o = 0, direction d (not unit). Returns the smallest t > 0 with the hit point t d.
inline double HitSphere(const Eigen::Vector3d& c, double r, const Eigen::Vector3d& d) {
  const double a = d.squaredNorm();
  const double b = d.dot(c);
  const double k = c.squaredNorm() - r * r;
  const double disc = b * b - a * k;
  if (disc < 0) return kInf;
  const double s = std::sqrt(disc);
  double t = (b - s) / a;
  if (t <= 0) t = (b + s) / a;  // the camera is inside the sphere
  return t > 0 ? t : kInf;
}

inline double HitBox(const Prim& p, const Eigen::Vector3d& d) {
  const Eigen::Vector3d o = p.box_from_cam * (-p.c);
  const Eigen::Vector3d db = p.box_from_cam * d;
  double t0 = -kInf, t1 = kInf;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(db[k]) < 1e-300) {
      if (std::abs(o[k]) > p.half[k]) return kInf;
      continue;
    }
    double ta = (-p.half[k] - o[k]) / db[k], tb = (p.half[k] - o[k]) / db[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return kInf;
  }
  if (t1 <= 0) return kInf;
  return t0 > 0 ? t0 : t1;
}

inline double HitPrim(const Prim& p, const Eigen::Vector3d& d) {
  return p.kind == Prim::kOccluderBox ? HitBox(p, d) : HitSphere(p.c, p.r, d);
}

struct ShadeParams {
  double background, foreground, occluder, limb, ambient;
  bool lit;
  Eigen::Vector3d light;  // unit, camera frame
};

inline double Shade(const ShadeParams& sp, const Prim& p, const Eigen::Vector3d& d, double t) {
  if (p.kind != Prim::kMarker) return sp.occluder;
  const Eigen::Vector3d n = (t * d - p.c) / p.r;
  double shade;
  if (sp.lit) {
    shade = sp.ambient + (1 - sp.ambient) * std::max(0.0, n.dot(sp.light));
  } else {
    const double mu = std::clamp(-n.dot(d) / d.norm(), 0.0, 1.0);
    shade = 1 - sp.limb * (1 - mu);
  }
  return sp.background + (sp.foreground - sp.background) * shade;
}

cv::Rect FullImage(const Camera& cam) { return cv::Rect(0, 0, cam.width, cam.height); }

// Pixel box of projected sample points plus a margin, clipped; nullopt if empty.
std::optional<cv::Rect> BoxOfPoints(const Camera& cam, const std::vector<Eigen::Vector2d>& uv,
                                    double margin_px) {
  double u0 = kInf, v0 = kInf, u1 = -kInf, v1 = -kInf;
  for (const Eigen::Vector2d& p : uv) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) return FullImage(cam);
    u0 = std::min(u0, p.x());
    v0 = std::min(v0, p.y());
    u1 = std::max(u1, p.x());
    v1 = std::max(v1, p.y());
  }
  // Pixel i covers u in [i - 0.5, i + 0.5].
  const double lo_u = std::floor(u0 - margin_px + 0.5), hi_u = std::ceil(u1 + margin_px - 0.5);
  const double lo_v = std::floor(v0 - margin_px + 0.5), hi_v = std::ceil(v1 + margin_px - 0.5);
  const int x0 = static_cast<int>(std::max(0.0, lo_u));
  const int y0 = static_cast<int>(std::max(0.0, lo_v));
  const int x1 = static_cast<int>(std::min<double>(cam.width - 1, hi_u));
  const int y1 = static_cast<int>(std::min<double>(cam.height - 1, hi_v));
  if (x1 < x0 || y1 < y0) return std::nullopt;
  return cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
}

// Two unit vectors completing `axis` (unit) to an orthonormal basis.
void Orthonormal(const Eigen::Vector3d& axis, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  const Eigen::Vector3d helper =
      std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  *e1 = axis.cross(helper).normalized();
  *e2 = axis.cross(*e1);
}

// Points of a sphere's silhouette (its tangent circle seen from the camera centre) in
// camera coordinates, inflated by `inflate` (> 1 makes the sampled polygon enclose the
// true curve). Empty if the sphere reaches behind the camera plane.
std::vector<Eigen::Vector3d> SilhouettePoints(const Eigen::Vector3d& c, double r, int n,
                                              double inflate) {
  std::vector<Eigen::Vector3d> out;
  const double c2 = c.squaredNorm();
  if (c.z() - r * inflate <= 1e-9 * std::sqrt(c2) || c2 <= r * r) return out;
  const double cn = std::sqrt(c2);
  const Eigen::Vector3d axis = c / cn;
  const Eigen::Vector3d center = c * (1 - r * r / c2);
  const double rho = r * std::sqrt(c2 - r * r) / cn * inflate;
  Eigen::Vector3d e1, e2;
  Orthonormal(axis, &e1, &e2);
  out.reserve(n);
  for (int k = 0; k < n; ++k) {
    const double phi = 2 * M_PI * k / n;
    out.push_back(center + rho * (std::cos(phi) * e1 + std::sin(phi) * e2));
  }
  return out;
}

std::optional<cv::Rect> SphereBoxInCam(const Camera& cam, const Eigen::Vector3d& c, double r) {
  if (c.z() + r <= 0) return std::nullopt;  // entirely behind the camera
  constexpr int kN = 32;
  // 1/cos(pi/N) makes the N-gon of samples circumscribe the circle; the rest is slack for
  // the distortion's curvature between samples.
  const std::vector<Eigen::Vector3d> pts =
      SilhouettePoints(c, r, kN, 1.0 / std::cos(M_PI / kN) + 0.01);
  if (pts.empty()) return FullImage(cam);  // straddles the camera plane: trace everything
  std::vector<Eigen::Vector2d> uv;
  uv.reserve(pts.size() + 1);
  for (const Eigen::Vector3d& p : pts) uv.push_back(cam.ImgFromCam(p));
  return BoxOfPoints(cam, uv, 2.0);
}

std::optional<cv::Rect> BoxBoxInCam(const Camera& cam, const Prim& p) {
  const Eigen::Matrix3d cam_from_box = p.box_from_cam.transpose();
  std::vector<Eigen::Vector2d> uv;
  constexpr int kPerEdge = 8;
  for (int axis = 0; axis < 3; ++axis) {
    const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
    for (int s1 = -1; s1 <= 1; s1 += 2) {
      for (int s2 = -1; s2 <= 1; s2 += 2) {
        for (int k = 0; k <= kPerEdge; ++k) {
          Eigen::Vector3d q;
          q[axis] = p.half[axis] * (2.0 * k / kPerEdge - 1);
          q[a1] = s1 * p.half[a1];
          q[a2] = s2 * p.half[a2];
          const Eigen::Vector3d pc = p.c + cam_from_box * q;
          // Part of the box is behind the camera plane: trace the whole image.
          if (pc.z() <= 1e-6) return FullImage(cam);
          uv.push_back(cam.ImgFromCam(pc));
        }
      }
    }
  }
  return BoxOfPoints(cam, uv, 2.0);
}

bool Contains(const cv::Rect& r, int x, int y) {
  return x >= r.x && y >= r.y && x < r.x + r.width && y < r.y + r.height;
}

struct SceneInCam {
  // slices[s][i]: primitive i at time slice s (occluders repeat unchanged).
  std::vector<std::vector<Prim>> slices;
  std::vector<cv::Rect> boxes;  // per primitive, union over slices
};

SceneInCam BuildScene(const Camera& cam, const std::vector<SphereInstance>& spheres,
                      const std::vector<Occluder>& occluders, const RenderOptions& opts) {
  SceneInCam scene;
  const Eigen::Matrix3d R = cam.cam_from_world.RotationMatrix();
  int n_t = 1;
  if (opts.exposure_s > 0) {
    if (opts.blur_time_samples > 0) {
      n_t = opts.blur_time_samples;
    } else {
      // About two slices per pixel of travel: estimate travel from the focal length.
      const Eigen::Matrix3d K = cam.CalibrationMatrix();
      const double f = std::max(std::abs(K(0, 0)), std::abs(K(1, 1)));
      double max_px = 0;
      for (const SphereInstance& s : spheres) {
        const double z = std::max(1.0, (cam.cam_from_world * s.center_in_world).z());
        max_px = std::max(max_px, f * s.velocity_mm_per_s.norm() * opts.exposure_s / z);
      }
      n_t = std::clamp(static_cast<int>(std::ceil(2 * max_px)), 1, 64);
    }
  }
  scene.slices.resize(n_t);
  std::vector<std::optional<cv::Rect>> boxes(spheres.size() + occluders.size());
  for (int s = 0; s < n_t; ++s) {
    const double dt = n_t == 1 ? 0.0 : opts.exposure_s * ((s + 0.5) / n_t - 0.5);
    std::vector<Prim>& prims = scene.slices[s];
    for (size_t i = 0; i < spheres.size(); ++i) {
      Prim p;
      p.kind = Prim::kMarker;
      p.c = cam.cam_from_world * (spheres[i].center_in_world + dt * spheres[i].velocity_mm_per_s);
      p.r = spheres[i].radius_mm;
      prims.push_back(p);
      // The box of the union over the exposure: every slice's box, so a curved path
      // is covered too.
      std::optional<cv::Rect> b = SphereBoxInCam(cam, p.c, p.r);
      if (b) boxes[i] = boxes[i] ? (*boxes[i] | *b) : *b;
    }
    for (size_t j = 0; j < occluders.size(); ++j) {
      const Occluder& o = occluders[j];
      Prim p;
      p.c = cam.cam_from_world * o.center_in_world;
      if (o.shape == Occluder::Shape::kSphere) {
        p.kind = Prim::kOccluderSphere;
        p.r = o.radius_mm;
      } else {
        p.kind = Prim::kOccluderBox;
        p.box_from_cam = (R * o.world_from_box.normalized().toRotationMatrix()).transpose();
        p.half = o.half_extents_mm;
      }
      prims.push_back(p);
      if (s == 0) {
        boxes[spheres.size() + j] =
            p.kind == Prim::kOccluderBox ? BoxBoxInCam(cam, p) : SphereBoxInCam(cam, p.c, p.r);
      }
    }
  }
  scene.boxes.resize(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) scene.boxes[i] = boxes[i] ? *boxes[i] : cv::Rect();
  return scene;
}

// Traces every pixel inside some primitive's box and hands (x, y, grey) to `sink`;
// pixels outside every box are background and are not visited.
template <typename Sink>
void TraceScene(const Camera& cam, const SceneInCam& scene, const RenderOptions& opts,
                Sink&& sink) {
  const std::shared_ptr<const RayTable> table = GetRayTable(cam);
  ShadeParams sp{opts.background,
                 opts.foreground,
                 opts.occluder_grey,
                 opts.limb_darkening,
                 opts.ambient,
                 opts.appearance == Appearance::kLitBall,
                 opts.light_in_cam.normalized()};
  const int S = opts.supersamples_per_axis;
  const int n_t = static_cast<int>(scene.slices.size());
  const double inv = 1.0 / (static_cast<double>(S) * S * n_t);
  const int n = static_cast<int>(scene.boxes.size());
  std::vector<int> candidates;
  for (int i = 0; i < n; ++i) {
    const cv::Rect& box = scene.boxes[i];
    if (box.area() == 0) continue;
    // Primitives whose box meets this one: the only ones that can cover its pixels.
    std::vector<int> overlap;
    for (int j = 0; j < n; ++j) {
      if (scene.boxes[j].area() > 0 && (scene.boxes[j] & box).area() > 0) overlap.push_back(j);
    }
    for (int y = box.y; y < box.y + box.height; ++y) {
      for (int x = box.x; x < box.x + box.width; ++x) {
        // A pixel is traced once, by the first primitive whose box holds it.
        candidates.clear();
        bool done_before = false;
        for (int j : overlap) {
          if (!Contains(scene.boxes[j], x, y)) continue;
          if (j < i) {
            done_before = true;
            break;
          }
          candidates.push_back(j);
        }
        if (done_before) continue;
        const Eigen::Vector2d& c00 = table->At(x, y);
        const Eigen::Vector2d& c10 = table->At(x + 1, y);
        const Eigen::Vector2d& c01 = table->At(x, y + 1);
        const Eigen::Vector2d& c11 = table->At(x + 1, y + 1);
        double sum = 0;
        for (int b = 0; b < S; ++b) {
          const double fv = (b + 0.5) / S;
          const Eigen::Vector2d left = c00 + fv * (c01 - c00);
          const Eigen::Vector2d right = c10 + fv * (c11 - c10);
          for (int a = 0; a < S; ++a) {
            const double fu = (a + 0.5) / S;
            const Eigen::Vector2d xy = left + fu * (right - left);
            const Eigen::Vector3d d(xy.x(), xy.y(), 1.0);
            for (int s = 0; s < n_t; ++s) {
              const std::vector<Prim>& prims = scene.slices[s];
              double best_t = kInf;
              int best = -1;
              for (int j : candidates) {
                const double t = HitPrim(prims[j], d);
                if (t < best_t) {
                  best_t = t;
                  best = j;
                }
              }
              sum += best < 0 ? opts.background : Shade(sp, prims[best], d, best_t);
            }
          }
        }
        sink(x, y, sum * inv);
      }
    }
  }
}

// Gaussian pixel noise, fast: one 64-bit draw of xoshiro256** gives four 16-bit
// indices into a table of the standard normal's quantiles at (i + 0.5) / 65536, i.e. an
// exact inverse-CDF sampler of N(0, 1) quantised to 65536 levels (tails cut at 4.17
// sigma). About 1 ns per pixel, against ~15 ns for std::normal_distribution, so noisy
// frames cost little more than clean ones.
class FastGaussian {
 public:
  explicit FastGaussian(uint64_t seed) {
    for (uint64_t& s : s_) {
      seed += 0x9e3779b97f4a7c15ULL;
      uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      s = z ^ (z >> 31);
    }
  }
  float Next() {
    if (left_ == 0) {
      bits_ = NextU64();
      left_ = 4;
    }
    const float z = Table()[bits_ & 0xffff];
    bits_ >>= 16;
    --left_;
    return z;
  }

 private:
  static uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t NextU64() {
    const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  static const std::vector<float>& Table() {
    static const std::vector<float> table = [] {
      // Invert Phi(z) = erfc(-z / sqrt 2) / 2 by walking a fine grid of z (monotone).
      std::vector<float> t(65536);
      const double dz = 1e-4;
      double z = -6.0, phi = 0.5 * std::erfc(-z / std::sqrt(2.0));
      for (int i = 0; i < 65536; ++i) {
        const double p = (i + 0.5) / 65536.0;
        double phi_next = 0.5 * std::erfc(-(z + dz) / std::sqrt(2.0));
        while (phi_next < p) {
          z += dz;
          phi = phi_next;
          phi_next = 0.5 * std::erfc(-(z + dz) / std::sqrt(2.0));
        }
        t[i] = static_cast<float>(z + dz * (p - phi) / (phi_next - phi));
      }
      return t;
    }();
    return table;
  }
  uint64_t s_[4];
  uint64_t bits_ = 0;
  int left_ = 0;
};

// Float image + noise -> 8-bit (rounded, saturated).
cv::Mat FinishWithNoise(const cv::Mat& f32, const RenderOptions& opts, std::mt19937_64* rng) {
  cv::Mat out(f32.size(), CV_8U);
  if (opts.noise_sigma > 0) {
    OCELLI_CHECK_MSG(rng != nullptr, "noise_sigma > 0 needs an rng");
    FastGaussian noise((*rng)());
    const float sigma = static_cast<float>(opts.noise_sigma);
    for (int y = 0; y < f32.rows; ++y) {
      const float* in = f32.ptr<float>(y);
      uchar* o = out.ptr<uchar>(y);
      for (int x = 0; x < f32.cols; ++x)
        o[x] = cv::saturate_cast<uchar>(in[x] + sigma * noise.Next());
    }
  } else {
    f32.convertTo(out, CV_8U);
  }
  return out;
}

}  // namespace

std::string RenderOptions::Validate() const {
  std::ostringstream os;
  if (supersamples_per_axis < 1 || supersamples_per_axis > 64) {
    os << "supersamples_per_axis must be in [1, 64], got " << supersamples_per_axis;
  } else if (!std::isfinite(background) || !std::isfinite(foreground) ||
             !std::isfinite(occluder_grey)) {
    os << "background, foreground and occluder_grey must be finite";
  } else if (!(limb_darkening >= 0 && limb_darkening <= 1)) {
    os << "limb_darkening must be in [0, 1], got " << limb_darkening;
  } else if (!(ambient >= 0 && ambient <= 1)) {
    os << "ambient must be in [0, 1], got " << ambient;
  } else if (!light_in_cam.allFinite() || light_in_cam.norm() < 1e-12) {
    os << "light_in_cam must be a finite non-zero direction";
  } else if (!(noise_sigma >= 0) || !std::isfinite(noise_sigma)) {
    os << "noise_sigma must be >= 0, got " << noise_sigma;
  } else if (!(exposure_s >= 0) || !std::isfinite(exposure_s)) {
    os << "exposure_s must be >= 0, got " << exposure_s;
  } else if (blur_time_samples < 0 || blur_time_samples > 1024) {
    os << "blur_time_samples must be in [0, 1024], got " << blur_time_samples;
  }
  return os.str();
}

cv::Mat RenderSceneFloat(const Camera& cam, const std::vector<SphereInstance>& spheres,
                         const std::vector<Occluder>& occluders, const RenderOptions& opts) {
  CheckCamera(cam);
  CheckOptions(opts);
  cv::Mat img(cam.height, cam.width, CV_32F, cv::Scalar(opts.background));
  const SceneInCam scene = BuildScene(cam, spheres, occluders, opts);
  TraceScene(cam, scene, opts,
             [&img](int x, int y, double v) { img.at<float>(y, x) = static_cast<float>(v); });
  return img;
}

cv::Mat RenderSpheresFloat(const Camera& cam, const std::vector<SphereInstance>& spheres,
                           const RenderOptions& opts) {
  return RenderSceneFloat(cam, spheres, {}, opts);
}

cv::Mat RenderScene(const Camera& cam, const std::vector<SphereInstance>& spheres,
                    const std::vector<Occluder>& occluders, const RenderOptions& opts,
                    std::mt19937_64* rng) {
  CheckCamera(cam);
  CheckOptions(opts);
  const SceneInCam scene = BuildScene(cam, spheres, occluders, opts);
  cv::Mat img(cam.height, cam.width, CV_8U);
  if (opts.noise_sigma > 0) {
    OCELLI_CHECK_MSG(rng != nullptr, "noise_sigma > 0 needs an rng");
    // Two passes straight into the 8-bit image, no float frame: background plus noise
    // everywhere, then the traced pixels with fresh noise draws (each pixel still gets
    // one independent N(0, sigma^2) on top of its noise-free value).
    FastGaussian noise((*rng)());
    const float sigma = static_cast<float>(opts.noise_sigma);
    const float bg = static_cast<float>(opts.background);
    for (int y = 0; y < img.rows; ++y) {
      uchar* o = img.ptr<uchar>(y);
      for (int x = 0; x < img.cols; ++x) o[x] = cv::saturate_cast<uchar>(bg + sigma * noise.Next());
    }
    TraceScene(cam, scene, opts, [&](int x, int y, double v) {
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(static_cast<float>(v) + sigma * noise.Next());
    });
  } else {
    img.setTo(cv::Scalar(cv::saturate_cast<uchar>(opts.background)));
    TraceScene(cam, scene, opts, [&img](int x, int y, double v) {
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(v);
    });
  }
  return img;
}

cv::Mat RenderSpheres(const Camera& cam, const std::vector<SphereInstance>& spheres,
                      const RenderOptions& opts, std::mt19937_64* rng) {
  return RenderScene(cam, spheres, {}, opts, rng);
}

cv::Mat RenderBoard(const Camera& cam, const ChessboardSpec& board, const Rigid3d& world_from_board,
                    const RenderOptions& opts, std::mt19937_64* rng) {
  CheckCamera(cam);
  CheckOptions(opts);
  const Rigid3d cam_from_board = cam.cam_from_world * world_from_board;
  const Eigen::Matrix3d R = cam_from_board.RotationMatrix();
  const Eigen::Vector3d t = cam_from_board.translation;
  const Eigen::Vector3d normal = R.col(2);
  const double plane_d = normal.dot(t);  // plane: normal . p = plane_d (camera frame)

  // Outline of board + margin, sampled along its edges for the pixel box.
  const double s = board.square_mm;
  const double x0 = -s - board.margin_mm, y0 = -s - board.margin_mm;
  const double x1 = (board.squares_x - 1) * s + board.margin_mm;
  const double y1 = (board.squares_y - 1) * s + board.margin_mm;
  std::optional<cv::Rect> box;
  {
    std::vector<Eigen::Vector2d> uv;
    bool behind = false;
    constexpr int kPerEdge = 16;
    for (int k = 0; k <= kPerEdge && !behind; ++k) {
      const double f = static_cast<double>(k) / kPerEdge;
      for (const Eigen::Vector3d& q :
           {Eigen::Vector3d(x0 + f * (x1 - x0), y0, 0), Eigen::Vector3d(x0 + f * (x1 - x0), y1, 0),
            Eigen::Vector3d(x0, y0 + f * (y1 - y0), 0),
            Eigen::Vector3d(x1, y0 + f * (y1 - y0), 0)}) {
        const Eigen::Vector3d pc = cam_from_board * q;
        if (pc.z() <= 1e-6) {
          behind = true;
          break;
        }
        uv.push_back(cam.ImgFromCam(pc));
      }
    }
    box = behind ? std::optional<cv::Rect>(FullImage(cam)) : BoxOfPoints(cam, uv, 2.0);
  }
  cv::Mat f32(cam.height, cam.width, CV_32F, cv::Scalar(opts.background));
  if (box) {
    const std::shared_ptr<const RayTable> table = GetRayTable(cam);
    const int S = opts.supersamples_per_axis;
    const double inv = 1.0 / (static_cast<double>(S) * S);
    const Eigen::Matrix3d board_from_cam = R.transpose();
    for (int y = box->y; y < box->y + box->height; ++y) {
      for (int x = box->x; x < box->x + box->width; ++x) {
        const Eigen::Vector2d& c00 = table->At(x, y);
        const Eigen::Vector2d& c10 = table->At(x + 1, y);
        const Eigen::Vector2d& c01 = table->At(x, y + 1);
        const Eigen::Vector2d& c11 = table->At(x + 1, y + 1);
        double sum = 0;
        for (int b = 0; b < S; ++b) {
          const double fv = (b + 0.5) / S;
          const Eigen::Vector2d left = c00 + fv * (c01 - c00);
          const Eigen::Vector2d right = c10 + fv * (c11 - c10);
          for (int a = 0; a < S; ++a) {
            const Eigen::Vector2d xy = left + ((a + 0.5) / S) * (right - left);
            const Eigen::Vector3d d(xy.x(), xy.y(), 1.0);
            const double nd = normal.dot(d);
            double grey = opts.background;
            if (std::abs(nd) > 1e-12) {
              const double tt = plane_d / nd;
              if (tt > 0) {
                const Eigen::Vector3d pb = board_from_cam * (tt * d - t);
                const double refl = board.ReflectanceAt(pb.x(), pb.y());
                if (refl >= 0) grey = kBoardBlackGrey + (kBoardWhiteGrey - kBoardBlackGrey) * refl;
              }
            }
            sum += grey;
          }
        }
        f32.at<float>(y, x) = static_cast<float>(sum * inv);
      }
    }
  }
  return FinishWithNoise(f32, opts, rng);
}

std::optional<Eigen::Vector2d> ProjectedCenter(const Camera& cam,
                                               const Eigen::Vector3d& p_in_world) {
  return cam.ImgFromWorld(p_in_world);
}

std::optional<cv::Rect> SphereImageBox(const Camera& cam, const Eigen::Vector3d& center_in_world,
                                       double radius_mm) {
  return SphereBoxInCam(cam, cam.cam_from_world * center_in_world, radius_mm);
}

SphereVisibility ComputeSphereVisibility(const Camera& cam,
                                         const std::vector<SphereInstance>& spheres, int index,
                                         const std::vector<Occluder>& occluders) {
  OCELLI_CHECK(index >= 0 && index < static_cast<int>(spheres.size()));
  SphereVisibility vis;
  const Eigen::Vector3d c = cam.cam_from_world * spheres[index].center_in_world;
  const double r = spheres[index].radius_mm;
  vis.in_front = c.z() - r > 0;
  if (!vis.in_front) return vis;

  const std::vector<Eigen::Vector3d> rim = SilhouettePoints(c, r, 64, 1.0);
  vis.inside_image = !rim.empty();
  for (const Eigen::Vector3d& p : rim) {
    if (!cam.InImage(cam.ImgFromCam(p))) {
      vis.inside_image = false;
      break;
    }
  }

  // The blockers in camera coordinates, at the frame time.
  RenderOptions still;
  SceneInCam scene = BuildScene(cam, spheres, occluders, still);
  const std::vector<Prim>& prims = scene.slices[0];
  // Rays spread over the silhouette's cone: rings of equal area, 16 rays per ring.
  const double cn = c.norm();
  const Eigen::Vector3d axis = c / cn;
  const double alpha = std::asin(std::min(1.0, r / cn));
  Eigen::Vector3d e1, e2;
  Orthonormal(axis, &e1, &e2);
  constexpr int kRings = 6, kPerRing = 16;
  int blocked = 0, total = 0;
  for (int ring = 0; ring < kRings; ++ring) {
    const double theta = alpha * 0.999 * std::sqrt((ring + 0.5) / kRings);
    for (int k = 0; k < kPerRing; ++k) {
      const double phi = 2 * M_PI * (k + 0.5 * ring) / kPerRing;
      const Eigen::Vector3d d =
          std::cos(theta) * axis + std::sin(theta) * (std::cos(phi) * e1 + std::sin(phi) * e2);
      const double t_self = HitPrim(prims[index], d);
      ++total;
      for (int j = 0; j < static_cast<int>(prims.size()); ++j) {
        if (j == index) continue;
        if (HitPrim(prims[j], d) < t_self) {
          ++blocked;
          break;
        }
      }
    }
  }
  vis.occluded_fraction = total > 0 ? static_cast<double>(blocked) / total : 0.0;
  vis.visible = vis.in_front && vis.inside_image && blocked == 0;
  return vis;
}

}  // namespace ocelli
