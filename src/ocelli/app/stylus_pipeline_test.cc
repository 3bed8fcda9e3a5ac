// The stylus touch probe end to end: the simulated stylus scenarios rendered into images,
// detected, triangulated, tracked as a rigid body (`ocelli track --bodies scenario`), then
// the probe layer: pivot calibration of the tip, touch points from the dwells, fits.
// Held to the goals: the tip within 0.1 mm of the true one, the touched points within
// 0.15 mm RMS of the true tip positions, the 50 mm (diameter) sphere's radius within
// 0.05 mm; and the plane, a cylinder and a circle through their true positions.
#include <gtest/gtest.h>

#include "ocelli/app/run_tracking.h"
#include "ocelli/probe/feature_fits.h"
#include "ocelli/probe/pivot_calibration.h"
#include "ocelli/probe/touch_points.h"
#include "ocelli/sim/stylus_scenarios.h"

namespace ocelli {
namespace {

std::vector<StylusPose> TrackStylus(const std::string& name) {
  TrackRunOptions o;
  o.source = "sim:builtin:" + name;
  o.bodies = "scenario";
  Result<TrackRunResult> run = RunTracking(o);
  EXPECT_TRUE(run.ok()) << run.status().message();
  if (!run.ok()) return {};
  EXPECT_EQ(run->summary["bodies"]["coverage"].get<double>(), 1.0) << name;
  Result<std::vector<StylusPose>> poses = StylusPosesFromRows(run->bodies, "stylus");
  EXPECT_TRUE(poses.ok()) << poses.status().message();
  return poses.ok() ? *poses : std::vector<StylusPose>{};
}

// Touches against the true tip of the dwell each lies in: one per dwell, RMS error.
double TouchErrorRms(const std::vector<TouchPoint>& touches, const StylusTruth& truth) {
  EXPECT_EQ(touches.size(), truth.touch_tips_mm.size());
  double ss = 0;
  int matched = 0;
  for (const TouchPoint& t : touches) {
    for (size_t k = 0; k < truth.dwells_s.size(); ++k) {
      if (t.time_s < truth.dwells_s[k].first || t.time_s > truth.dwells_s[k].second) continue;
      ss += (t.tip_mm - truth.touch_tips_mm[k]).squaredNorm();
      ++matched;
    }
  }
  EXPECT_EQ(matched, static_cast<int>(truth.touch_tips_mm.size()));
  return matched ? std::sqrt(ss / matched) : 1e9;
}

TEST(StylusPipeline, PivotTouchesAndFitsMeetTheGoals) {
  Result<StylusScenario> pivot = BuildStylusScenario("stylus-pivot");
  ASSERT_TRUE(pivot.ok());
  const std::vector<StylusPose> pivot_poses = TrackStylus("stylus-pivot");
  Result<PivotCalibration> cal = CalibratePivot(pivot_poses);
  ASSERT_TRUE(cal.ok()) << cal.status().message();
  const double tip_error = (cal->tip_in_body_mm - pivot->truth.tip_in_body_mm).norm();
  std::printf(
      "pivot: %d poses, tip error %.4f mm (sd %.4f), residual RMS %.4f max %.4f mm, "
      "spread %.1f deg\n",
      cal->poses, tip_error, cal->tip_sd_mm, cal->residual_rms_mm, cal->residual_max_mm,
      cal->rotation_spread_deg);
  EXPECT_LE(tip_error, 0.1);
  EXPECT_LE((cal->pivot_in_world_mm - pivot->truth.pivot_in_world_mm).norm(), 0.1);
  EXPECT_GE(cal->poses, 250);  // of 301: few left out as badly fitted

  StylusTip tip;
  tip.body = "stylus";
  tip.tip_in_body_mm = cal->tip_in_body_mm;
  tip.tip_radius_mm = pivot->truth.tip_radius_mm;  // the ball's maker's figure

  Result<StylusScenario> sphere = BuildStylusScenario("stylus-sphere-50");
  ASSERT_TRUE(sphere.ok());
  Result<std::vector<TouchPoint>> touches =
      TouchPointsFromDwells(TrackStylus("stylus-sphere-50"), tip);
  ASSERT_TRUE(touches.ok()) << touches.status().message();
  const double touch_rms = TouchErrorRms(*touches, sphere->truth);
  std::vector<Eigen::Vector3d> p, shafts;
  for (const TouchPoint& t : *touches) {
    p.push_back(t.tip_mm);
    shafts.push_back(t.shaft_dir);
  }
  FeatureFitOptions fo;
  fo.tip_radius_mm = tip.tip_radius_mm;
  Result<Feature> ball = FitFeature(FeatureKind::kSphere, p, shafts, fo);
  ASSERT_TRUE(ball.ok()) << ball.status().message();
  const double radius_error = ball->radius_mm - sphere->truth.artefact_radius_mm;
  std::printf(
      "sphere: %zu touches, error RMS %.4f mm; radius %.4f mm (error %+.4f), centre "
      "off by %.4f mm, form %.4f mm\n",
      touches->size(), touch_rms, ball->radius_mm, radius_error,
      (ball->point - sphere->truth.artefact_point_mm).norm(), ball->form_mm);
  EXPECT_LE(touch_rms, 0.15);
  EXPECT_TRUE(ball->stylus_outside);  // inferred from the shafts
  EXPECT_LE(std::abs(radius_error), 0.05);
  EXPECT_LE((ball->point - sphere->truth.artefact_point_mm).norm(), 0.1);
  // The ring of touches 6-11 (55 deg from the top) as a circle of tip centres: radius
  // (R + r) sin 55 deg, centre (R + r) cos 55 deg above the sphere's.
  const std::vector<Eigen::Vector3d> ring(p.begin() + 6, p.end());
  Result<Feature> circle = FitFeature(FeatureKind::kCircle, ring, {}, FeatureFitOptions());
  ASSERT_TRUE(circle.ok()) << circle.status().message();
  const double rr = sphere->truth.artefact_radius_mm + tip.tip_radius_mm;
  const Eigen::Vector3d ring_centre =
      sphere->truth.artefact_point_mm + rr * std::cos(55 * M_PI / 180) * Eigen::Vector3d::UnitZ();
  std::printf("circle: radius error %+.4f mm, centre off by %.4f mm\n",
              circle->radius_mm - rr * std::sin(55 * M_PI / 180),
              (circle->point - ring_centre).norm());
  EXPECT_NEAR(circle->radius_mm, rr * std::sin(55 * M_PI / 180), 0.05);
  EXPECT_LE((circle->point - ring_centre).norm(), 0.05);

  Result<StylusScenario> plane = BuildStylusScenario("stylus-plane");
  ASSERT_TRUE(plane.ok());
  touches = TouchPointsFromDwells(TrackStylus("stylus-plane"), tip);
  ASSERT_TRUE(touches.ok()) << touches.status().message();
  const double plane_touch_rms = TouchErrorRms(*touches, plane->truth);
  p.clear();
  shafts.clear();
  for (const TouchPoint& t : *touches) {
    p.push_back(t.tip_mm);
    shafts.push_back(t.shaft_dir);
  }
  Result<Feature> face = FitFeature(FeatureKind::kPlane, p, shafts, fo);
  ASSERT_TRUE(face.ok()) << face.status().message();
  const double offset =
      plane->truth.artefact_normal.dot(face->point - plane->truth.artefact_point_mm);
  const double angle_deg =
      std::acos(std::min(1.0, face->direction.dot(plane->truth.artefact_normal))) * 180 / M_PI;
  std::printf(
      "plane: %zu touches, error RMS %.4f mm; off the true plane by %+.4f mm, normal "
      "%.4f deg off, form %.4f mm\n",
      touches->size(), plane_touch_rms, offset, angle_deg, face->form_mm);
  EXPECT_LE(plane_touch_rms, 0.15);
  EXPECT_LE(std::abs(offset), 0.05);
  EXPECT_LE(angle_deg, 0.1);

  Result<StylusScenario> cyl = BuildStylusScenario("stylus-cylinder-40");
  ASSERT_TRUE(cyl.ok());
  touches = TouchPointsFromDwells(TrackStylus("stylus-cylinder-40"), tip);
  ASSERT_TRUE(touches.ok()) << touches.status().message();
  const double cyl_touch_rms = TouchErrorRms(*touches, cyl->truth);
  p.clear();
  shafts.clear();
  for (const TouchPoint& t : *touches) {
    p.push_back(t.tip_mm);
    shafts.push_back(t.shaft_dir);
  }
  Result<Feature> shaft = FitFeature(FeatureKind::kCylinder, p, shafts, fo);
  ASSERT_TRUE(shaft.ok()) << shaft.status().message();
  const Eigen::Vector3d axis = cyl->truth.artefact_normal;
  const Eigen::Vector3d d = shaft->point - cyl->truth.artefact_point_mm;
  const double axis_off = (d - d.dot(axis) * axis).norm();
  const double axis_deg =
      std::acos(std::min(1.0, std::abs(shaft->direction.dot(axis)))) * 180 / M_PI;
  std::printf(
      "cylinder: %zu touches, error RMS %.4f mm; radius %.4f mm (error %+.4f), axis "
      "%.4f mm and %.4f deg off\n",
      touches->size(), cyl_touch_rms, shaft->radius_mm,
      shaft->radius_mm - cyl->truth.artefact_radius_mm, axis_off, axis_deg);
  EXPECT_LE(cyl_touch_rms, 0.15);
  EXPECT_TRUE(shaft->stylus_outside);
  EXPECT_NEAR(shaft->radius_mm, cyl->truth.artefact_radius_mm, 0.05);
  EXPECT_LE(axis_off, 0.05);
  EXPECT_LE(axis_deg, 0.1);
}

}  // namespace
}  // namespace ocelli
