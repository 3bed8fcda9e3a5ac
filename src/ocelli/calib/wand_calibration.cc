#include "ocelli/calib/wand_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <ceres/sphere_manifold.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <random>
#include <set>

#include "ocelli/geometry/triangulation.h"
#include "ocelli/util/check.h"

namespace ocelli {

std::string ValidateWandOffsets(const std::vector<double>& offsets_mm) {
  if (offsets_mm.size() != 2 && offsets_mm.size() != 3) {
    return std::to_string(offsets_mm.size()) +
           " marker positions given: a wand has 2 (0,L) or 3 (0,A,B) markers";
  }
  for (double v : offsets_mm) {
    if (!std::isfinite(v)) return "the wand's marker positions must be finite numbers";
  }
  if (offsets_mm[0] != 0) return "the first marker must be at 0 (it is the wand's origin)";
  if (offsets_mm.size() == 2) {
    if (!(offsets_mm[1] > 0)) return "a 2-marker wand's length (0,L) must be > 0";
  } else {
    const double a = offsets_mm[1], b = offsets_mm[2];
    if (!(a > 0 && b > a)) return "a 3-marker wand's positions must be 0 < A < B";
    if (std::abs(a / b - 0.5) < 0.1)
      return "the middle marker is too near the middle (within 10% of B / 2): the ends look "
             "alike";
  }
  return "";
}

std::string WandCalibrationOptions::Validate() const {
  if (std::string e = ValidateWandOffsets(offsets_mm); !e.empty()) return e;
  if (!(noise_px > 0 && std::isfinite(noise_px))) return "noise_px must be > 0";
  if (!(gate_sigmas > 1)) return "gate_sigmas must be > 1";
  if (!(collinear_tol_px > 0)) return "collinear_tol_px must be > 0";
  if (min_pair_frames < 5) return "min_pair_frames must be >= 5";
  if (coverage_cols < 1 || coverage_rows < 1) return "the coverage grid needs >= 1 cell";
  if (max_iterations < 1) return "max_iterations must be >= 1";
  return "";
}

namespace {

// Reprojection of wand marker `offset` (mm along the unit axis d from marker 0 at o).
template <typename Model>
struct WandReprojectionCost {
  WandReprojectionCost(double offset, const Eigen::Vector2d& observed)
      : offset_(offset), observed_(observed) {}
  template <typename T>
  bool operator()(const T* intrinsics, const T* aa, const T* t, const T* o, const T* d,
                  T* residual) const {
    const T p[3] = {o[0] + T(offset_) * d[0], o[1] + T(offset_) * d[1], o[2] + T(offset_) * d[2]};
    T q[3];
    ceres::AngleAxisRotatePoint(aa, p, q);
    for (int k = 0; k < 3; ++k) q[k] += t[k];
    T u, v;
    Model::ImgFromCam(intrinsics, q[0], q[1], q[2], &u, &v);
    residual[0] = u - T(observed_.x());
    residual[1] = v - T(observed_.y());
    return true;
  }
  static ceres::CostFunction* Create(double offset, const Eigen::Vector2d& obs) {
    return new ceres::AutoDiffCostFunction<WandReprojectionCost, 2, Model::kNumParams, 3, 3, 3, 3>(
        new WandReprojectionCost(offset, obs));
  }
  double offset_;
  Eigen::Vector2d observed_;
};

ceres::CostFunction* MakeWandCost(CameraModelId id, double offset, const Eigen::Vector2d& obs) {
  switch (id) {
#define OCELLI_CASE(M) \
  case M::kId:         \
    return WandReprojectionCost<M>::Create(offset, obs);
    OCELLI_CAMERA_MODEL_CASES(OCELLI_CASE)
#undef OCELLI_CASE
  }
  OCELLI_CHECK_MSG(false, "unknown model");
}

struct PoseParams {
  std::array<double, 3> aa{};
  std::array<double, 3> t{};
  static PoseParams From(const Rigid3d& r) {
    PoseParams p;
    const Eigen::Matrix3d R = r.RotationMatrix();
    ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(R.data()), p.aa.data());
    for (int k = 0; k < 3; ++k) p.t[k] = r.translation(k);
    return p;
  }
  Rigid3d ToRigid() const {
    double Rm[9];
    ceres::AngleAxisToRotationMatrix(aa.data(), ceres::ColumnMajorAdapter3x3(Rm));
    return Rigid3d(Eigen::Matrix3d(Eigen::Map<const Eigen::Matrix3d>(Rm)),
                   Eigen::Vector3d(t[0], t[1], t[2]));
  }
};

// One camera's ordered wand in one frame (the first n entries, n the wand's markers).
struct OrderedObs {
  int frame = 0;
  int camera = 0;
  std::array<Eigen::Vector2d, 3> px;
  std::array<Eigen::Vector2d, 3> xy;  // normalised undistorted
  bool used = true;
  // A 2-marker wand's ends the other way round.
  void SwapEnds() {
    std::swap(px[0], px[1]);
    std::swap(xy[0], xy[1]);
  }
};

// The squared Sampson distance of x2^T E x1 = 0 (normalised image coordinates).
double SampsonSq(const Eigen::Matrix3d& E, const Eigen::Vector2d& x1, const Eigen::Vector2d& x2) {
  const Eigen::Vector3d a = E * x1.homogeneous();
  const Eigen::Vector3d b = E.transpose() * x2.homogeneous();
  const double r = x2.homogeneous().dot(a);
  const double den = a.x() * a.x() + a.y() * a.y() + b.x() * b.x() + b.y() * b.y();
  return den > 0 ? r * r / den : 1e300;
}

// E = [t]x R of j_from_i = (R, t): x_j^T E x_i = 0.
Eigen::Matrix3d EssentialOf(const Rigid3d& j_from_i) {
  const Eigen::Vector3d t = j_from_i.translation;
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  return tx * j_from_i.RotationMatrix();
}

// The 8-point essential matrix of exactly 8 correspondences, projected onto the
// essential matrices (singular values 1, 1, 0).
Eigen::Matrix3d EightPointEssential(const std::array<Eigen::Vector2d, 8>& x1,
                                    const std::array<Eigen::Vector2d, 8>& x2) {
  Eigen::Matrix<double, 8, 9> A;
  for (int r = 0; r < 8; ++r) {
    const Eigen::Vector3d a = x1[r].homogeneous(), b = x2[r].homogeneous();
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) A(r, 3 * i + j) = b(i) * a(j);
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, 8, 9>> svd(A, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 9, 1> e = svd.matrixV().col(8);
  Eigen::Matrix3d E;
  E << e(0), e(1), e(2), e(3), e(4), e(5), e(6), e(7), e(8);
  Eigen::JacobiSVD<Eigen::Matrix3d> s(E, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return s.matrixU() * Eigen::Vector3d(1, 1, 0).asDiagonal() * s.matrixV().transpose();
}

// A 2-marker wand seen by cameras i and j in the same frames: ends[f] = {a0, a1, b0, b1}
// (normalised; a of camera i, b of camera j, each camera's ends in the order detected).
// Per frame: 0 if a0-b0 and a1-b1 are the same ends, 1 if crossed, -1 if neither pairing
// fits the epipolar geometry best explaining the frames, or both do (step 2).
std::vector<int> PairWandEnds(const std::vector<std::array<Eigen::Vector2d, 4>>& ends, double thr) {
  const int n = static_cast<int>(ends.size());
  std::vector<int> pairing(n, -1);
  if (n < 4) return pairing;
  const double thr2 = thr * thr;
  // The worse end's squared distance of frame f under E, paired straight (0) or crossed.
  auto cost = [&](const Eigen::Matrix3d& E, int f, int crossed) {
    const auto& e = ends[f];
    return std::max(SampsonSq(E, e[0], e[2 + crossed]), SampsonSq(E, e[1], e[3 - crossed]));
  };
  // Deterministic: the same detections give the same calibration.
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> pick(0, n - 1);
  int best_inliers = -1;
  double best_sum = 0;
  Eigen::Matrix3d best_E = Eigen::Matrix3d::Zero();
  int needed = 500;  // hypotheses of 4 frames, lowered as the inlier ratio is learnt
  for (int it = 0; it < needed && it < 500; ++it) {
    std::array<int, 4> f;
    for (int k = 0; k < 4; ++k) {
      do {
        f[k] = pick(rng);
      } while (std::find(f.begin(), f.begin() + k, f[k]) != f.begin() + k);
    }
    for (int mask = 0; mask < 16; ++mask) {
      std::array<Eigen::Vector2d, 8> x1, x2;
      for (int k = 0; k < 4; ++k) {
        const int crossed = (mask >> k) & 1;
        x1[2 * k] = ends[f[k]][0];
        x2[2 * k] = ends[f[k]][2 + crossed];
        x1[2 * k + 1] = ends[f[k]][1];
        x2[2 * k + 1] = ends[f[k]][3 - crossed];
      }
      const Eigen::Matrix3d E = EightPointEssential(x1, x2);
      int inliers = 0;
      double sum = 0;
      for (int g = 0; g < n; ++g) {
        const double c = std::min(cost(E, g, 0), cost(E, g, 1));
        if (c < thr2) {
          ++inliers;
          sum += c;
        }
      }
      if (inliers > best_inliers || (inliers == best_inliers && sum < best_sum)) {
        best_inliers = inliers;
        best_sum = sum;
        best_E = E;
      }
    }
    // Enough draws for 4 inlier frames at 99.9% (the 16 pairings cover the ends).
    const double w = static_cast<double>(best_inliers) / n;
    const double p4 = w * w * w * w;
    if (p4 > 1 - 1e-9) break;
    if (p4 > 0) {
      needed =
          static_cast<int>(std::clamp(std::ceil(std::log(1e-3) / std::log1p(-p4)), 20.0, 500.0));
    }
  }
  for (int g = 0; g < n; ++g) {
    const double c0 = cost(best_E, g, 0), c1 = cost(best_E, g, 1);
    // The better pairing must fit and the other clearly not (a wand along the epipolar
    // plane fits both ways).
    if (std::min(c0, c1) < thr2 && std::max(c0, c1) > 9 * thr2) pairing[g] = c1 < c0;
  }
  return pairing;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

// Free triangulation of one point from normalised views; nullopt if degenerate.
std::optional<Eigen::Vector3d> Triangulate(const std::vector<Matrix34d>& P,
                                           const std::vector<Eigen::Vector2d>& xy) {
  if (P.size() < 2) return std::nullopt;
  Result<Eigen::Vector3d> X = TriangulateDlt(P, xy);
  if (!X.ok()) return std::nullopt;
  return *X;
}

// Undistorted pixels of a pinhole with the camera's focal length: lines stay lines, and
// lengths are in the camera's pixels.
Eigen::Vector2d UndistortedPx(const Camera& camera, const Eigen::Vector2d& px) {
  const Eigen::Matrix3d K = camera.CalibrationMatrix();
  return 0.5 * (K(0, 0) + K(1, 1)) * camera.CamFromImg(px);
}

// A 2-marker wand's ends, in the order detected (step 1): false if not 2 blobs or too
// short in the image.
bool TakeWandEnds(const Camera& camera, const WandCalibrationOptions& options,
                  const std::vector<Eigen::Vector2d>& blobs_px,
                  std::array<Eigen::Vector2d, 3>* ends_px) {
  if (blobs_px.size() != 2) return false;
  if ((UndistortedPx(camera, blobs_px[0]) - UndistortedPx(camera, blobs_px[1])).norm() <
      options.min_length_px)
    return false;
  (*ends_px)[0] = blobs_px[0];
  (*ends_px)[1] = blobs_px[1];
  return true;
}

}  // namespace

bool OrderWandBlobs(const Camera& camera, const WandCalibrationOptions& options,
                    const std::vector<Eigen::Vector2d>& blobs_px,
                    std::array<Eigen::Vector2d, 3>* ordered_px) {
  if (options.offsets_mm.size() != 3 || blobs_px.size() != 3) return false;
  std::array<Eigen::Vector2d, 3> u;
  for (int k = 0; k < 3; ++k) u[k] = UndistortedPx(camera, blobs_px[k]);
  // The ends are the farthest pair.
  int mid = 0;
  double longest = -1;
  for (int k = 0; k < 3; ++k) {
    const double d = (u[(k + 1) % 3] - u[(k + 2) % 3]).norm();
    if (d > longest) {
      longest = d;
      mid = k;
    }
  }
  if (longest < options.min_length_px) return false;
  const int a = (mid + 1) % 3, b = (mid + 2) % 3;
  const Eigen::Vector2d axis = (u[b] - u[a]) / longest;
  const Eigen::Vector2d rel = u[mid] - u[a];
  const double off_line = std::abs(axis.x() * rel.y() - axis.y() * rel.x());
  if (off_line > options.collinear_tol_px) return false;
  const double ratio = rel.dot(axis) / longest;  // of the middle marker, from end a
  const double r0 = options.offsets_mm[1] / options.offsets_mm[2];
  // Perspective moves the ratio; halfway between r0 and 1 - r0 is where it is ambiguous.
  const double margin = 0.25 * std::abs(1 - 2 * r0);
  if (std::abs(ratio - 0.5) < margin) return false;
  const bool a_is_zero = std::abs(ratio - r0) < std::abs((1 - ratio) - r0);
  (*ordered_px)[0] = blobs_px[a_is_zero ? a : b];
  (*ordered_px)[1] = blobs_px[mid];
  (*ordered_px)[2] = blobs_px[a_is_zero ? b : a];
  return true;
}

Result<WandCalibrationResult> CalibrateWand(const Rig& rig,
                                            const std::vector<WandObservation>& observations,
                                            const WandCalibrationOptions& options) {
  if (std::string e = options.Validate(); !e.empty()) {
    return Status::InvalidArgument("wand calibration options: " + e);
  }
  const int nc = static_cast<int>(rig.cameras.size());
  if (nc < 2) return Status::InvalidArgument("wand calibration needs >= 2 cameras");
  const int nm = static_cast<int>(options.offsets_mm.size());
  const double length = options.offsets_mm.back();
  const bool two = nm == 2;
  auto cam_name = [&](int c) { return "camera " + std::to_string(rig.cameras[c].camera_id.value); };

  // 1. Order each camera's wand.
  WandCalibrationResult result;
  result.quality.cameras.resize(nc);
  std::vector<OrderedObs> obs;
  std::set<std::pair<int, int>> seen;
  for (const WandObservation& o : observations) {
    if (o.camera < 0 || o.camera >= nc) {
      return Status::InvalidArgument("wand observation of frame " + std::to_string(o.frame) +
                                     " names camera index " + std::to_string(o.camera) + " of " +
                                     std::to_string(nc));
    }
    if (!seen.insert({o.frame, o.camera}).second) {
      return Status::InvalidArgument(cam_name(o.camera) + " has two observations of frame " +
                                     std::to_string(o.frame));
    }
    OrderedObs w;
    w.frame = o.frame;
    w.camera = o.camera;
    const Camera& cam = rig.cameras[o.camera];
    if (!(two ? TakeWandEnds(cam, options, o.blobs_px, &w.px)
              : OrderWandBlobs(cam, options, o.blobs_px, &w.px))) {
      ++result.quality.cameras[o.camera].rejected;
      continue;
    }
    for (int k = 0; k < nm; ++k) w.xy[k] = cam.CamFromImg(w.px[k]);
    obs.push_back(w);
  }
  // frame -> camera -> index into obs
  std::map<int, std::map<int, int>> by_frame;
  for (size_t i = 0; i < obs.size(); ++i) by_frame[obs[i].frame][obs[i].camera] = i;

  // 2. Pairwise relative poses.
  struct Pair {
    int inliers = 0;
    Rigid3d j_from_i;
  };
  std::map<std::pair<int, int>, Pair> pairs;
  // The epipolar threshold of cameras i and j, normalised image units.
  auto threshold = [&](int i, int j) {
    const Eigen::Matrix3d Ki = rig.cameras[i].CalibrationMatrix();
    const Eigen::Matrix3d Kj = rig.cameras[j].CalibrationMatrix();
    const double f = 0.25 * (Ki(0, 0) + Ki(1, 1) + Kj(0, 0) + Kj(1, 1));
    return std::max(1.0, 4 * options.noise_px) / f;
  };
  for (int i = 0; i < nc; ++i) {
    for (int j = i + 1; j < nc; ++j) {
      const double thr = threshold(i, j);
      std::vector<std::pair<int, int>> shared;  // (obs of i, obs of j)
      for (const auto& [frame, cams] : by_frame) {
        auto a = cams.find(i), b = cams.find(j);
        if (a != cams.end() && b != cams.end()) shared.push_back({a->second, b->second});
      }
      if (static_cast<int>(shared.size()) < options.min_pair_frames) continue;
      // With 2 markers, which end of j's wand is which of i's, frame by frame.
      std::vector<int> crossed(shared.size(), 0);
      if (two) {
        std::vector<std::array<Eigen::Vector2d, 4>> ends;
        for (const auto& [a, b] : shared)
          ends.push_back({obs[a].xy[0], obs[a].xy[1], obs[b].xy[0], obs[b].xy[1]});
        crossed = PairWandEnds(ends, thr);
      }
      std::vector<cv::Point2d> p1, p2;
      std::vector<int> frames;
      for (size_t s = 0; s < shared.size(); ++s) {
        if (crossed[s] < 0) continue;
        const OrderedObs &a = obs[shared[s].first], &b = obs[shared[s].second];
        frames.push_back(a.frame);
        for (int k = 0; k < nm; ++k) {
          const int kb = crossed[s] ? nm - 1 - k : k;
          p1.emplace_back(a.xy[k].x(), a.xy[k].y());
          p2.emplace_back(b.xy[kb].x(), b.xy[kb].y());
        }
      }
      if (static_cast<int>(frames.size()) < options.min_pair_frames) continue;
      cv::Mat mask;
      const cv::Mat E = cv::findEssentialMat(p1, p2, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.9999,
                                             thr, 2000, mask);
      if (E.rows != 3 || E.cols != 3) continue;
      cv::Mat R, t;
      const int good = cv::recoverPose(E, p1, p2, cv::Mat::eye(3, 3, CV_64F), R, t, mask);
      if (good < nm * options.min_pair_frames) continue;
      Eigen::Matrix3d Re;
      Eigen::Vector3d te;
      cv::cv2eigen(R, Re);
      cv::cv2eigen(t, te);
      // Scale: the triangulated wand's length.
      const Rigid3d j_from_i(Re, te);
      const std::vector<Matrix34d> P = {Rigid3d().ToMatrix3x4(), j_from_i.ToMatrix3x4()};
      std::vector<double> lengths;
      int inlier_frames = 0;
      for (size_t fi = 0; fi < frames.size(); ++fi) {
        bool all = true;
        for (int k = 0; k < nm; ++k) all = all && mask.at<uchar>(nm * fi + k) != 0;
        if (!all) continue;
        std::optional<Eigen::Vector3d> X[2];
        for (int e = 0; e < 2; ++e) {
          const int r = nm * fi + e * (nm - 1);  // the wand's ends
          X[e] = Triangulate(
              P, {Eigen::Vector2d(p1[r].x, p1[r].y), Eigen::Vector2d(p2[r].x, p2[r].y)});
        }
        if (!X[0] || !X[1]) continue;
        lengths.push_back((*X[1] - *X[0]).norm());
        ++inlier_frames;
      }
      if (inlier_frames < options.min_pair_frames) continue;
      const double scale = length / Median(lengths);
      pairs[{i, j}] = {inlier_frames, Rigid3d(Re, scale * te)};
    }
  }

  // 3. Maximum spanning tree (Prim) from the best-connected camera.
  std::vector<double> degree(nc, 0);
  for (const auto& [ij, p] : pairs) {
    degree[ij.first] += p.inliers;
    degree[ij.second] += p.inliers;
  }
  const int root =
      static_cast<int>(std::max_element(degree.begin(), degree.end()) - degree.begin());
  result.root_camera = root;
  std::vector<bool> placed(nc, false);
  std::vector<Rigid3d> cam_from_world(nc);
  placed[root] = true;
  for (int added = 1; added < nc; ++added) {
    int best_p = -1, best_c = -1, best_w = 0;
    for (const auto& [ij, p] : pairs) {
      const auto [i, j] = ij;
      if (placed[i] == placed[j] || p.inliers <= best_w) continue;
      best_w = p.inliers;
      best_p = placed[i] ? i : j;
      best_c = placed[i] ? j : i;
    }
    if (best_c < 0) {
      std::string missing;
      for (int c = 0; c < nc; ++c)
        if (!placed[c]) missing += (missing.empty() ? "" : ", ") + cam_name(c);
      return Status::Degenerate("wand calibration: " + missing +
                                " shared too few wand frames with the other cameras (need " +
                                std::to_string(options.min_pair_frames) +
                                " per pair): wave the wand where they overlap");
    }
    const Pair& p = pairs.at({std::min(best_p, best_c), std::max(best_p, best_c)});
    const Rigid3d c_from_p = best_p < best_c ? p.j_from_i : p.j_from_i.Inverse();
    cam_from_world[best_c] = c_from_p * cam_from_world[best_p];
    placed[best_c] = true;
    result.tree.push_back({best_p, best_c});
  }

  // 3b. A 2-marker wand's ends labelled across each frame's cameras by the chained poses.
  if (two) {
    for (const auto& [frame, cams] : by_frame) {
      std::vector<int> members;  // obs indices
      for (const auto& [c, i] : cams) members.push_back(i);
      const int m = static_cast<int>(members.size());
      if (m < 2) continue;  // no wand this frame either way
      // From reference r: each camera's pairing against the ones labelled so far (-1: left
      // out), and how many were labelled.
      std::vector<int> best_flip;
      int best_count = 0;
      for (int r = 0; r < m; ++r) {
        std::vector<int> flip(m, -1);
        flip[r] = 0;
        int count = 1;
        for (int u = 0; u < m; ++u) {
          if (u == r) continue;
          const OrderedObs& b = obs[members[u]];
          double cost[2] = {0, 0}, bound = 0;
          int against = 0;
          for (int l = 0; l < m; ++l) {
            if (flip[l] < 0) continue;
            const OrderedObs& a = obs[members[l]];
            const Eigen::Matrix3d E =
                EssentialOf(cam_from_world[b.camera] * cam_from_world[a.camera].Inverse());
            const Eigen::Vector2d a0 = a.xy[flip[l]], a1 = a.xy[1 - flip[l]];
            for (int x = 0; x < 2; ++x) {
              cost[x] += std::max(SampsonSq(E, a0, b.xy[x]), SampsonSq(E, a1, b.xy[1 - x]));
            }
            const double thr = threshold(a.camera, b.camera);
            bound += thr * thr;
            ++against;
          }
          if (against == 0) continue;
          // The chained poses are rough: a looser fit than the pairs' RANSAC, the other
          // pairing clearly worse.
          const int x = cost[1] < cost[0];
          if (cost[x] < 16 * bound && cost[1 - x] > 4 * cost[x] + 16 * bound) {
            flip[u] = x;
            ++count;
          }
        }
        if (count > best_count) {
          best_count = count;
          best_flip = flip;
        }
      }
      for (int u = 0; u < m; ++u) {
        OrderedObs& o = obs[members[u]];
        if (best_count < 2 || best_flip[u] < 0) {
          o.used = false;
          ++result.quality.cameras[o.camera].rejected;
        } else if (best_flip[u] == 1) {
          o.SwapEnds();
        }
      }
    }
  }

  // 4. Initial wands, then the bundle adjustment.
  struct WandParams {
    std::array<double, 3> o{};
    std::array<double, 3> d{};
  };
  auto triangulate_markers = [&](const std::map<int, int>& cams, const std::vector<Rigid3d>& poses,
                                 std::array<std::optional<Eigen::Vector3d>, 3>* X) {
    std::vector<Matrix34d> P;
    std::array<std::vector<Eigen::Vector2d>, 3> xy;
    for (const auto& [c, i] : cams) {
      if (!obs[i].used) continue;
      P.push_back(poses[c].ToMatrix3x4());
      for (int k = 0; k < nm; ++k) xy[k].push_back(obs[i].xy[k]);
    }
    for (int k = 0; k < nm; ++k) (*X)[k] = Triangulate(P, xy[k]);
  };
  std::map<int, WandParams> wands;
  for (const auto& [frame, cams] : by_frame) {
    if (cams.size() < 2) continue;
    std::array<std::optional<Eigen::Vector3d>, 3> X;
    triangulate_markers(cams, cam_from_world, &X);
    if (!X[0] || !X[nm - 1]) continue;
    const Eigen::Vector3d axis = *X[nm - 1] - *X[0];
    if (std::abs(axis.norm() - length) > 0.2 * length) continue;
    WandParams w;
    const Eigen::Vector3d d = axis.normalized();
    for (int k = 0; k < 3; ++k) {
      w.o[k] = (*X[0])(k);
      w.d[k] = d(k);
    }
    wands[frame] = w;
  }
  if (wands.empty()) return Status::Degenerate("wand calibration: no frame's wand triangulates");

  std::vector<PoseParams> cam_params(nc);
  for (int c = 0; c < nc; ++c) cam_params[c] = PoseParams::From(cam_from_world[c]);
  std::vector<std::vector<double>> intrinsics(nc);
  for (int c = 0; c < nc; ++c) intrinsics[c] = rig.cameras[c].params;

  auto solve = [&](double huber_px) -> Status {
    ceres::Problem problem;
    for (const OrderedObs& o : obs) {
      if (!o.used) continue;
      auto w = wands.find(o.frame);
      if (w == wands.end()) continue;
      for (int k = 0; k < nm; ++k) {
        problem.AddResidualBlock(
            MakeWandCost(rig.cameras[o.camera].model_id, options.offsets_mm[k], o.px[k]),
            new ceres::HuberLoss(huber_px), intrinsics[o.camera].data(),
            cam_params[o.camera].aa.data(), cam_params[o.camera].t.data(), w->second.o.data(),
            w->second.d.data());
      }
    }
    for (int c = 0; c < nc; ++c) {
      if (problem.HasParameterBlock(intrinsics[c].data()))
        problem.SetParameterBlockConstant(intrinsics[c].data());
    }
    for (auto& [frame, w] : wands) {
      if (problem.HasParameterBlock(w.d.data()))
        problem.SetManifold(w.d.data(), new ceres::SphereManifold<3>());
    }
    if (problem.HasParameterBlock(cam_params[root].aa.data())) {
      problem.SetParameterBlockConstant(cam_params[root].aa.data());
      problem.SetParameterBlockConstant(cam_params[root].t.data());
    }
    ceres::Solver::Options sopts;
    sopts.linear_solver_type = ceres::SPARSE_SCHUR;
    sopts.max_num_iterations = options.max_iterations;
    sopts.function_tolerance = 1e-12;
    sopts.gradient_tolerance = 1e-12;
    sopts.parameter_tolerance = 1e-12;
    ceres::Solver::Summary summary;
    ceres::Solve(sopts, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      return Status::Degenerate("wand bundle adjustment failed: " + summary.message);
    }
    return Status::Ok();
  };
  auto poses = [&]() {
    std::vector<Rigid3d> out(nc);
    for (int c = 0; c < nc; ++c) out[c] = cam_params[c].ToRigid();
    return out;
  };
  // Worst marker residual (px) of each observation under the current solution.
  auto residual_of = [&](const OrderedObs& o, const std::vector<Rigid3d>& pose,
                         std::array<double, 3>* r) {
    const WandParams& w = wands.at(o.frame);
    const Eigen::Vector3d org(w.o[0], w.o[1], w.o[2]), d(w.d[0], w.d[1], w.d[2]);
    Camera cam = rig.cameras[o.camera];
    cam.cam_from_world = pose[o.camera];
    r->fill(0);
    for (int k = 0; k < nm; ++k) {
      const Eigen::Vector3d p_cam = cam.cam_from_world * (org + options.offsets_mm[k] * d);
      (*r)[k] = p_cam.z() > 0 ? (cam.ImgFromCam(p_cam) - o.px[k]).norm() : 1e9;
    }
  };

  if (Status s = solve(2 * options.noise_px); !s.ok()) return s;
  // The residual gate, from the noise the residuals show (a 2-D residual's norm has median
  // 1.1774 sigma), never below the noise expected.
  for (int round = 0; round < 2; ++round) {
    const std::vector<Rigid3d> pose = poses();
    // A 2-marker wand's ends: the pairing that fits the adjusted wand.
    bool relabelled = false;
    if (two) {
      for (OrderedObs& o : obs) {
        if (!o.used || !wands.count(o.frame)) continue;
        std::array<double, 3> r, swapped;
        residual_of(o, pose, &r);
        o.SwapEnds();
        residual_of(o, pose, &swapped);
        if (std::max(swapped[0], swapped[1]) < std::max(r[0], r[1])) {
          relabelled = true;
        } else {
          o.SwapEnds();
        }
      }
    }
    std::vector<double> norms;
    for (const OrderedObs& o : obs) {
      if (!o.used || !wands.count(o.frame)) continue;
      std::array<double, 3> r;
      residual_of(o, pose, &r);
      norms.insert(norms.end(), r.begin(), r.begin() + nm);
    }
    const double sigma = std::max(Median(norms) / 1.1774, 0.25 * options.noise_px);
    const double gate = options.gate_sigmas * sigma;
    int dropped = 0;
    for (OrderedObs& o : obs) {
      if (!o.used || !wands.count(o.frame)) continue;
      std::array<double, 3> r;
      residual_of(o, pose, &r);
      if (std::max({r[0], r[1], r[2]}) > gate) {
        o.used = false;
        ++result.quality.cameras[o.camera].rejected;
        ++dropped;
      }
    }
    if (dropped == 0 && !relabelled) break;
    // Frames left with one camera carry no information.
    for (auto& [frame, cams] : by_frame) {
      int n = 0;
      for (const auto& [c, i] : cams) n += obs[i].used;
      if (n < 2) wands.erase(frame);
    }
    if (Status s = solve(2 * sigma); !s.ok()) return s;
  }

  // Results and quality.
  const std::vector<Rigid3d> pose = poses();
  for (int c = 0; c < nc; ++c) {
    Camera cam = rig.cameras[c];
    cam.cam_from_world = pose[c];
    result.rig.cameras.push_back(cam);
  }
  result.rig.world_frame = "wand: the frame of " + cam_name(root) + " (no floor set)";
  WandQuality& q = result.quality;
  q.markers = nm;
  q.coverage_cols = options.coverage_cols;
  q.coverage_rows = options.coverage_rows;
  std::vector<double> sse(nc, 0);
  double sse_all = 0;
  int n_all = 0;
  for (int c = 0; c < nc; ++c) q.cameras[c].coverage.assign(q.coverage_cols * q.coverage_rows, 0);
  for (const OrderedObs& o : obs) {
    if (!o.used || !wands.count(o.frame)) continue;
    std::array<double, 3> r;
    residual_of(o, pose, &r);
    WandCameraQuality& cq = q.cameras[o.camera];
    ++cq.observations;
    const Camera& cam = rig.cameras[o.camera];
    for (int k = 0; k < nm; ++k) {
      sse[o.camera] += r[k] * r[k];
      sse_all += r[k] * r[k];
      ++n_all;
      const int col =
          std::clamp(static_cast<int>((o.px[k].x() + 0.5) / cam.width * q.coverage_cols), 0,
                     q.coverage_cols - 1);
      const int row =
          std::clamp(static_cast<int>((o.px[k].y() + 0.5) / cam.height * q.coverage_rows), 0,
                     q.coverage_rows - 1);
      ++cq.coverage[row * q.coverage_cols + col];
    }
  }
  for (int c = 0; c < nc; ++c) {
    WandCameraQuality& cq = q.cameras[c];
    cq.rms_px = cq.observations > 0 ? std::sqrt(sse[c] / (nm * cq.observations)) : 0;
    const int covered = static_cast<int>(
        std::count_if(cq.coverage.begin(), cq.coverage.end(), [](int n) { return n > 0; }));
    cq.coverage_fraction = static_cast<double>(covered) / cq.coverage.size();
  }
  q.rms_px = n_all > 0 ? std::sqrt(sse_all / n_all) : 0;

  std::vector<double> errors;
  q.volume_min_mm = Eigen::Vector3d::Constant(1e300);
  q.volume_max_mm = Eigen::Vector3d::Constant(-1e300);
  for (const auto& [frame, w] : wands) {
    const Eigen::Vector3d org(w.o[0], w.o[1], w.o[2]), d(w.d[0], w.d[1], w.d[2]);
    std::vector<Eigen::Vector3d> m(nm);
    for (int k = 0; k < nm; ++k) m[k] = org + options.offsets_mm[k] * d;
    result.markers_in_world[frame] = m;
    int kept = 0;
    for (const auto& [c, i] : by_frame.at(frame)) kept += obs[i].used;
    result.cameras_in_frame[frame] = kept;
    const Eigen::Vector3d centre = org + 0.5 * length * d;
    q.volume_min_mm = q.volume_min_mm.cwiseMin(centre);
    q.volume_max_mm = q.volume_max_mm.cwiseMax(centre);
    std::array<std::optional<Eigen::Vector3d>, 3> X;
    triangulate_markers(by_frame.at(frame), pose, &X);
    if (X[0] && X[nm - 1]) errors.push_back((*X[nm - 1] - *X[0]).norm() - length);
  }
  q.frames = static_cast<int>(wands.size());
  if (!errors.empty()) {
    double s = 0, s2 = 0, worst = 0;
    for (double e : errors) {
      s += e;
      s2 += e * e;
      worst = std::max(worst, std::abs(e));
    }
    const double n = static_cast<double>(errors.size());
    q.length_error_mean_mm = s / n;
    q.length_error_rms_mm = std::sqrt(s2 / n);
    q.length_error_sd_mm =
        std::sqrt(std::max(0.0, s2 / n - q.length_error_mean_mm * q.length_error_mean_mm));
    q.length_error_worst_mm = worst;
  }
  return result;
}

nlohmann::json WandCalibrationJson(const WandCalibrationResult& res) {
  const WandQuality& q = res.quality;
  nlohmann::json j;
  j["method"] = "wand";
  j["wand_markers"] = q.markers;
  j["root_camera"] = res.rig.cameras.at(res.root_camera).camera_id.value;
  j["rms_px"] = q.rms_px;
  j["frames"] = q.frames;
  j["wand_length_error_mean_mm"] = q.length_error_mean_mm;
  j["wand_length_error_sd_mm"] = q.length_error_sd_mm;
  j["wand_length_error_rms_mm"] = q.length_error_rms_mm;
  j["wand_length_error_worst_mm"] = q.length_error_worst_mm;
  j["volume_min_mm"] = {q.volume_min_mm.x(), q.volume_min_mm.y(), q.volume_min_mm.z()};
  j["volume_max_mm"] = {q.volume_max_mm.x(), q.volume_max_mm.y(), q.volume_max_mm.z()};
  j["cameras"] = nlohmann::json::array();
  for (size_t c = 0; c < res.rig.cameras.size(); ++c) {
    const WandCameraQuality& cq = q.cameras[c];
    nlohmann::json grid = nlohmann::json::array();
    for (int r = 0; r < q.coverage_rows; ++r) {
      grid.push_back(std::vector<int>(cq.coverage.begin() + r * q.coverage_cols,
                                      cq.coverage.begin() + (r + 1) * q.coverage_cols));
    }
    const Eigen::Vector3d centre = res.rig.cameras[c].CenterInWorld();
    j["cameras"].push_back({{"id", res.rig.cameras[c].camera_id.value},
                            {"observations", cq.observations},
                            {"rejected", cq.rejected},
                            {"rms_px", cq.rms_px},
                            {"coverage_fraction", cq.coverage_fraction},
                            {"center_mm", {centre.x(), centre.y(), centre.z()}},
                            {"coverage", grid}});
  }
  return j;
}

std::string WandCalibrationReport(const WandCalibrationResult& res) {
  const WandQuality& q = res.quality;
  std::string out;
  char line[160];
  std::snprintf(line, sizeof(line), "%-8s %8s %8s %8s %9s\n", "camera", "frames", "rejected",
                "rms_px", "coverage");
  out += line;
  for (size_t c = 0; c < res.rig.cameras.size(); ++c) {
    const WandCameraQuality& cq = q.cameras[c];
    std::snprintf(line, sizeof(line), "%-8lld %8d %8d %8.4f %8.0f%%\n",
                  static_cast<long long>(res.rig.cameras[c].camera_id.value), cq.observations,
                  cq.rejected, cq.rms_px, 100 * cq.coverage_fraction);
    out += line;
  }
  std::snprintf(line, sizeof(line),
                "wand length error over %d frames: mean %+.4f mm, sd %.4f mm, rms %.4f mm, "
                "worst %.4f mm\n",
                q.frames, q.length_error_mean_mm, q.length_error_sd_mm, q.length_error_rms_mm,
                q.length_error_worst_mm);
  out += line;
  std::snprintf(line, sizeof(line),
                "volume swept by the wand's centre: x %.0f..%.0f, y %.0f..%.0f, z %.0f..%.0f mm\n",
                q.volume_min_mm.x(), q.volume_max_mm.x(), q.volume_min_mm.y(), q.volume_max_mm.y(),
                q.volume_min_mm.z(), q.volume_max_mm.z());
  out += line;
  out += "coverage of each image (' ' none, '.' < 5, 'o' < 20, '#' more markers per cell):\n";
  for (size_t c = 0; c < res.rig.cameras.size(); ++c) {
    out += "camera " + std::to_string(res.rig.cameras[c].camera_id.value) + "\n";
    const WandCameraQuality& cq = q.cameras[c];
    out += "  +" + std::string(q.coverage_cols, '-') + "+\n";
    for (int r = 0; r < q.coverage_rows; ++r) {
      out += "  |";
      for (int k = 0; k < q.coverage_cols; ++k) {
        const int n = cq.coverage[r * q.coverage_cols + k];
        out += n == 0 ? ' ' : n < 5 ? '.' : n < 20 ? 'o' : '#';
      }
      out += "|\n";
    }
    out += "  +" + std::string(q.coverage_cols, '-') + "+\n";
  }
  return out;
}

}  // namespace ocelli
