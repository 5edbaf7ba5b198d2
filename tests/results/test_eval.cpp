// Evaluation against known answers: alignment recovers known transforms, ATE/RPE match closed
// forms, association handles jitter and gaps.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "tptio/core/error.h"
#include "tptio/results/eval.h"

using namespace tptio;
using namespace tptio::results;

namespace {

constexpr double kDeg = M_PI / 180.0;

/// A non-planar, turning trajectory (well conditioned for every alignment), 10 Hz.
Trajectory curvedTrajectory(int n = 300, Timestamp t0 = 1'000'000'000'000LL) {
  Trajectory traj;
  for (int i = 0; i < n; ++i) {
    const double s = 0.1 * i;
    const Vec3 p(3.0 * std::cos(0.5 * s), 2.0 * std::sin(0.7 * s), 0.5 * std::sin(0.3 * s) + 0.2 * s);
    const Vec3 phi(0.3 * std::sin(0.2 * s), 0.2 * std::cos(0.3 * s), 0.5 * s);
    traj.push_back({t0 + static_cast<Timestamp>(i) * 100'000'000LL, SE3(so3::expQuat(phi), p)});
  }
  return traj;
}

/// est = A * gt (A = T_est_gt): every pose moved by the same rigid transform.
Trajectory transformed(const Trajectory& gt, const SE3& A, double scale = 1.0) {
  Trajectory out = gt;
  for (auto& p : out) p.T_w_b = SE3(A.q * p.T_w_b.q, scale * (A.q * p.T_w_b.t) + A.t);
  return out;
}

/// Straight line along x, 1 m per pose, identity orientation.
Trajectory straightLine(int n) {
  Trajectory traj;
  for (int i = 0; i < n; ++i) traj.push_back({static_cast<Timestamp>(i) * 50'000'000LL, SE3(Quat::Identity(), Vec3(i, 0, 0))});
  return traj;
}

void expectAteZero(const EvalResult& r) {
  EXPECT_LT(r.ate_trans_m.rmse, 1e-9);
  EXPECT_LT(r.ate_trans_m.max, 1e-9);
  EXPECT_LT(r.ate_rot_deg.rmse, 1e-6);
  EXPECT_LT(r.rpe_frame_trans_m.rmse, 1e-9);
  for (const auto& s : r.rpe) EXPECT_LT(s.trans_m.max, 1e-9);
}

}  // namespace

TEST(Stats, NumpyDefinitions) {
  const ErrorStats s = computeStats({4, 1, 3, 2});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_DOUBLE_EQ(computeStats({5, 1, 3}).median, 3);
  EXPECT_TRUE(std::isnan(computeStats({}).rmse));
}

TEST(Align, Se3RecoversAKnownRigidTransform) {
  const Trajectory gt = curvedTrajectory();
  const SE3 A(so3::expQuat(Vec3(0.4, -0.3, 1.2)), Vec3(10.0, -4.0, 2.5));
  const Trajectory est = transformed(gt, A);
  EvalOptions o;
  o.alignment = Alignment::SE3;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_EQ(r.associated_poses, gt.size());
  expectAteZero(r);
  const SE3 Ainv = A.inverse();  // the alignment is T_gt_est
  EXPECT_LT((r.align.R - Ainv.R()).norm(), 1e-9);
  EXPECT_LT((r.align.t - Ainv.t).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(r.align.s, 1.0);
  EXPECT_FALSE(r.align.degenerate);
}

TEST(Align, PosYawRecoversAYawOnlyTransform) {
  const Trajectory gt = curvedTrajectory();
  const SE3 A(Quat(Eigen::AngleAxisd(2.5, Vec3::UnitZ())), Vec3(-3.0, 7.0, 1.0));
  const Trajectory est = transformed(gt, A);
  for (Alignment m : {Alignment::PosYaw, Alignment::SE3}) {
    EvalOptions o;
    o.alignment = m;
    const EvalResult r = evaluate(gt, est, o);
    expectAteZero(r);
    EXPECT_LT((r.align.R - A.inverse().R()).norm(), 1e-9) << toString(m);
    EXPECT_LT((r.align.t - A.inverse().t).norm(), 1e-9) << toString(m);
  }
}

TEST(Align, Sim3RecoversScale) {
  const Trajectory gt = curvedTrajectory();
  const SE3 A(so3::expQuat(Vec3(-0.2, 0.5, -2.0)), Vec3(1.0, 2.0, 3.0));
  const double scale = 0.37;  // est = scale * A * gt
  const Trajectory est = transformed(gt, A, scale);
  EvalOptions o;
  o.alignment = Alignment::Sim3;
  const EvalResult r = evaluate(gt, est, o);
  expectAteZero(r);
  EXPECT_NEAR(r.align.s, 1.0 / scale, 1e-9);
  EXPECT_LT((r.align.R - A.R().transpose()).norm(), 1e-9);
  // p_gt = s R p_est + t with p_est = scale*A.R p_gt + A.t  =>  t = -s R A.t
  EXPECT_LT((r.align.t + r.align.s * r.align.R * A.t).norm(), 1e-9);
  // SE(3) alone cannot explain the scale.
  o.alignment = Alignment::SE3;
  EXPECT_GT(evaluate(gt, est, o).ate_trans_m.rmse, 0.5);
}

TEST(Align, MatchesEigenUmeyamaOnNoisyData) {
  const Trajectory gt = curvedTrajectory(200);
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.05);
  const SE3 A(so3::expQuat(Vec3(0.3, 0.1, -0.7)), Vec3(2, 1, 0));
  std::vector<Vec3> pe, pg;
  Eigen::Matrix3Xd src(3, gt.size()), dst(3, gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) {
    pg.push_back(gt[i].T_w_b.t);
    pe.push_back(1.3 * (A * gt[i].T_w_b.t) + Vec3(noise(rng), noise(rng), noise(rng)));
    src.col(static_cast<Eigen::Index>(i)) = pe.back();
    dst.col(static_cast<Eigen::Index>(i)) = pg.back();
  }
  for (bool with_scale : {false, true}) {
    const Eigen::Matrix4d T = Eigen::umeyama(src, dst, with_scale);
    const AlignmentResult a = alignPositions(pe, pg, with_scale ? Alignment::Sim3 : Alignment::SE3);
    const double s = with_scale ? std::cbrt(T.topLeftCorner<3, 3>().determinant()) : 1.0;
    EXPECT_NEAR(a.s, s, 1e-9);
    EXPECT_LT((a.s * a.R - T.topLeftCorner<3, 3>()).norm(), 1e-9);
    EXPECT_LT((a.t - T.topRightCorner<3, 1>()).norm(), 1e-9);
  }
}

TEST(Align, PosYawIsTheLeastSquaresYaw) {
  // Noisy, with a roll/pitch offset: the closed-form yaw must minimize the position cost.
  const Trajectory gt = curvedTrajectory(200);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  const Mat3 Rt = (Eigen::AngleAxisd(-1.1, Vec3::UnitZ()) * Eigen::AngleAxisd(0.05, Vec3::UnitX())).toRotationMatrix();
  std::vector<Vec3> pe, pg;
  for (const auto& p : gt) {
    pg.push_back(p.T_w_b.t);
    pe.push_back(Rt * p.T_w_b.t + Vec3(1, 2, 3) + Vec3(noise(rng), noise(rng), noise(rng)));
  }
  const AlignmentResult a = alignPositions(pe, pg, Alignment::PosYaw);
  EXPECT_NEAR(a.R(2, 2), 1.0, 1e-12);  // a rotation about z only
  auto cost = [&](double dyaw) {
    const Mat3 R = Eigen::AngleAxisd(dyaw, Vec3::UnitZ()).toRotationMatrix() * a.R;
    Vec3 me = Vec3::Zero(), mg = Vec3::Zero();
    for (std::size_t i = 0; i < pe.size(); ++i) {
      me += pe[i];
      mg += pg[i];
    }
    const Vec3 t = (mg - R * me) / static_cast<double>(pe.size());
    double c = 0;
    for (std::size_t i = 0; i < pe.size(); ++i) c += (pg[i] - R * pe[i] - t).squaredNorm();
    return c;
  };
  const double c0 = cost(0.0);
  for (double d : {1e-3, -1e-3, 1e-2, -1e-2, 0.3}) EXPECT_LT(c0, cost(d)) << d;
}

TEST(Align, PosYawDoesNotRemoveARollOffset) {
  // gt moves along y; est is gt rolled by alpha about x (through the origin): positions
  // (0, y cos a, y sin a). Yaw-only alignment finds yaw 0 and the residual of each pose is
  // |y - ybar| * 2 sin(a/2); the rotation error is alpha everywhere.
  const double alpha = 10.0 * kDeg;
  Trajectory gt, est;
  const Quat roll(Eigen::AngleAxisd(alpha, Vec3::UnitX()));
  for (int i = 0; i < 21; ++i) {
    const Timestamp t = static_cast<Timestamp>(i) * 100'000'000LL;
    gt.push_back({t, SE3(Quat::Identity(), Vec3(0, 0.5 * i, 0))});
    est.push_back({t, SE3(roll, roll * Vec3(0, 0.5 * i, 0))});
  }
  // mean of (y - ybar)^2 for y = 0.5 i, i = 0..20: 0.25 * (21^2 - 1) / 12
  const double expected_rmse = 2.0 * std::sin(alpha / 2) * std::sqrt(0.25 * (21.0 * 21.0 - 1.0) / 12.0);
  EvalOptions o;
  o.alignment = Alignment::PosYaw;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_NEAR(std::atan2(r.align.R(1, 0), r.align.R(0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(r.ate_trans_m.rmse, expected_rmse, 1e-9);
  EXPECT_NEAR(r.ate_trans_m.max, 5.0 * 2.0 * std::sin(alpha / 2), 1e-9);  // |y - ybar| = 5 at the ends
  EXPECT_NEAR(r.ate_rot_deg.mean, 10.0, 1e-9);
  EXPECT_NEAR(r.ate_rot_deg.max, 10.0, 1e-9);
  // The full SE(3) alignment removes the roll. (A straight line: the rotation about it is
  // undetermined, so only the positions are exact.)
  o.alignment = Alignment::SE3;
  const EvalResult r3 = evaluate(gt, est, o);
  EXPECT_LT(r3.ate_trans_m.rmse, 1e-9);
  EXPECT_TRUE(r3.align.degenerate);
}

TEST(Ate, ConstantTranslationOffsetWithoutAlignment) {
  const Trajectory gt = curvedTrajectory();
  const Vec3 offset(0.3, -0.4, 1.2);  // |offset| = 1.3
  const Trajectory est = transformed(gt, SE3(Quat::Identity(), offset));
  EvalOptions o;
  o.alignment = Alignment::None;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_NEAR(r.ate_trans_m.rmse, 1.3, 1e-12);
  EXPECT_NEAR(r.ate_trans_m.mean, 1.3, 1e-12);
  EXPECT_NEAR(r.ate_trans_m.median, 1.3, 1e-12);
  EXPECT_NEAR(r.ate_trans_m.max, 1.3, 1e-12);
  EXPECT_NEAR(r.ate_trans_m.min, 1.3, 1e-12);
  EXPECT_NEAR(r.ate_trans_m.std, 0.0, 1e-9);
  EXPECT_LT(r.ate_rot_deg.max, 1e-9);
  EXPECT_NEAR(r.ate_percent_of_length, 100.0 * 1.3 / r.path_length_m, 1e-12);
  // A constant offset does not change relative motion.
  EXPECT_LT(r.rpe_frame_trans_m.max, 1e-9);
  // With alignment it disappears.
  o.alignment = Alignment::PosYaw;
  EXPECT_LT(evaluate(gt, est, o).ate_trans_m.rmse, 1e-9);
}

TEST(Ate, ConstantRotationErrorOfKnownAngle) {
  const Trajectory gt = curvedTrajectory();
  Trajectory est = gt;
  const Quat err(Eigen::AngleAxisd(3.0 * kDeg, Vec3(1, -2, 0.5).normalized()));
  for (auto& p : est) p.T_w_b.q = p.T_w_b.q * err;  // body-frame error: positions unchanged
  EvalOptions o;
  o.alignment = Alignment::None;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_NEAR(r.ate_rot_deg.rmse, 3.0, 1e-9);
  EXPECT_NEAR(r.ate_rot_deg.mean, 3.0, 1e-9);
  EXPECT_NEAR(r.ate_rot_deg.median, 3.0, 1e-9);
  EXPECT_NEAR(r.ate_rot_deg.max, 3.0, 1e-9);
  EXPECT_LT(r.ate_trans_m.max, 1e-12);
}

TEST(PathLength, KnownPolyline) {
  EXPECT_DOUBLE_EQ(pathLength({Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0), Vec3(0, 0, 0)}), 4.0);
  EXPECT_DOUBLE_EQ(pathLength({Vec3(0, 0, 0), Vec3(3, 4, 0), Vec3(3, 4, 12)}), 17.0);
  EXPECT_DOUBLE_EQ(pathLength({Vec3(1, 2, 3)}), 0.0);
  const EvalResult r = evaluate(straightLine(11), straightLine(11));
  EXPECT_DOUBLE_EQ(r.path_length_m, 10.0);
}

TEST(Rpe, ScaleDriftMatchesClosedForm) {
  // gt: 100 m straight line, 1 m steps; est: positions scaled by (1 + k). Over a segment of
  // d metres the relative translation error is k * d, for the 101 - d start poses.
  const double k = 0.02;
  const Trajectory gt = straightLine(101);
  Trajectory est = gt;
  for (auto& p : est) p.T_w_b.t *= 1.0 + k;
  EvalOptions o;
  o.alignment = Alignment::None;
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_EQ(r.rpe.size(), 5u);  // path 100 m >= 80 m: the ov_eval defaults
  const double defaults[] = {8, 16, 24, 32, 40};
  for (std::size_t s = 0; s < 5; ++s) {
    const double d = defaults[s];
    EXPECT_DOUBLE_EQ(r.rpe[s].length_m, d);
    EXPECT_EQ(r.rpe[s].trans_m.count, static_cast<std::size_t>(101 - d));
    EXPECT_NEAR(r.rpe[s].trans_m.mean, k * d, 1e-9);
    EXPECT_NEAR(r.rpe[s].trans_m.rmse, k * d, 1e-9);
    EXPECT_NEAR(r.rpe[s].trans_m.median, k * d, 1e-9);
    EXPECT_NEAR(r.rpe[s].trans_mean_percent, 100.0 * k, 1e-7);
    EXPECT_LT(r.rpe[s].rot_deg.max, 1e-9);
  }
  EXPECT_EQ(r.rpe_frame_trans_m.count, 100u);
  EXPECT_NEAR(r.rpe_frame_trans_m.rmse, k, 1e-12);
  // Sim(3) alignment removes a pure scale error, relative errors included.
  o.alignment = Alignment::Sim3;
  const EvalResult rs = evaluate(gt, est, o);
  EXPECT_NEAR(rs.align.s, 1.0 / (1.0 + k), 1e-12);
  EXPECT_LT(rs.rpe[4].trans_m.max, 1e-9);
}

TEST(Rpe, HeadingDriftMatchesClosedForm) {
  // est orientation drifts by omega per step (about z), positions exact. Relative error over n
  // steps from pose i: rotation n*omega, translation n * 2 |sin(i*omega/2)|.
  const double omega = 0.1 * kDeg;
  const int N = 101;
  const Trajectory gt = straightLine(N);
  Trajectory est = gt;
  for (int i = 0; i < N; ++i) est[i].T_w_b.q = Quat(Eigen::AngleAxisd(i * omega, Vec3::UnitZ()));
  EvalOptions o;
  o.alignment = Alignment::None;
  o.segment_lengths_m = {10.0};
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_EQ(r.rpe.size(), 1u);
  EXPECT_FALSE(r.segments_default);
  EXPECT_EQ(r.rpe[0].rot_deg.count, 91u);
  EXPECT_NEAR(r.rpe[0].rot_deg.mean, 10 * 0.1, 1e-9);
  EXPECT_NEAR(r.rpe[0].rot_deg.max, 10 * 0.1, 1e-9);
  std::vector<double> seg_t, frame_t;
  for (int i = 0; i + 10 < N; ++i) seg_t.push_back(10.0 * 2.0 * std::fabs(std::sin(i * omega / 2)));
  for (int i = 0; i + 1 < N; ++i) frame_t.push_back(2.0 * std::fabs(std::sin(i * omega / 2)));
  const ErrorStats es = computeStats(seg_t), ef = computeStats(frame_t);
  EXPECT_NEAR(r.rpe[0].trans_m.rmse, es.rmse, 1e-9);
  EXPECT_NEAR(r.rpe[0].trans_m.mean, es.mean, 1e-9);
  EXPECT_NEAR(r.rpe[0].trans_m.median, es.median, 1e-9);
  EXPECT_NEAR(r.rpe_frame_trans_m.rmse, ef.rmse, 1e-9);
  EXPECT_NEAR(r.rpe_frame_rot_deg.rmse, 0.1, 1e-9);
  // ATE rotation grows linearly: error of pose i is i * 0.1 deg.
  EXPECT_NEAR(r.ate_rot_deg.max, 10.0, 1e-9);
  EXPECT_NEAR(r.ate_rot_deg.mean, 5.0, 1e-9);
}

TEST(Rpe, DefaultSegmentsFollowShortPaths) {
  EXPECT_EQ(defaultSegmentLengths(100.0), (std::vector<double>{8, 16, 24, 32, 40}));
  EXPECT_EQ(defaultSegmentLengths(80.0), (std::vector<double>{8, 16, 24, 32, 40}));
  const auto s40 = defaultSegmentLengths(40.0);
  ASSERT_EQ(s40.size(), 5u);
  const double e40[] = {4, 8, 12, 16, 20};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(s40[i], e40[i], 1e-12);
  const auto s7 = defaultSegmentLengths(7.4);  // 0.74 1.48 2.22 2.96 3.7 -> 2 digits
  const double e7[] = {0.74, 1.5, 2.2, 3.0, 3.7};
  ASSERT_EQ(s7.size(), 5u);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(s7[i], e7[i], 1e-12);
  EXPECT_TRUE(defaultSegmentLengths(0.0).empty());
  // A 20 m path: segments 2..10 m, all with start poses.
  const EvalResult r = evaluate(straightLine(21), straightLine(21));
  ASSERT_EQ(r.rpe.size(), 5u);
  EXPECT_DOUBLE_EQ(r.rpe[4].length_m, 10.0);
  EXPECT_EQ(r.rpe[4].trans_m.count, 11u);
}

TEST(Associate, NearestWithinToleranceWithJitterAndGaps) {
  // gt at 200 Hz; est at 20 Hz with +-3 ms jitter, a dropout, and poses outside the gt span.
  Trajectory gt, est;
  const Timestamp t0 = 1403715274302140000LL;
  for (int i = 0; i < 2000; ++i) gt.push_back({t0 + i * 5'000'000LL, SE3()});
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> jitter(-3'000'000, 3'000'000);
  std::vector<Timestamp> expected_gt;
  est.push_back({t0 - 1'000'000'000LL, SE3()});  // before gt: no match
  for (int k = 1; k < 200; ++k) {
    if (k >= 50 && k < 60) continue;  // tracking lost
    const Timestamp nominal = t0 + k * 50'000'000LL;
    const Timestamp t = nominal + jitter(rng);
    est.push_back({t, SE3()});
    // nearest 5 ms gt sample
    const double rel = static_cast<double>(t - t0) / 5e6;
    expected_gt.push_back(static_cast<Timestamp>(std::llround(rel)));
  }
  est.push_back({t0 + 11'000'000'000LL, SE3()});  // after gt
  const Association a = associate(gt, est, 0.01);
  ASSERT_EQ(a.size(), expected_gt.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(static_cast<Timestamp>(a.gt_index[i]), expected_gt[i]);
    EXPECT_LE(std::llabs(gt[a.gt_index[i]].t - est[a.est_index[i]].t), 2'500'000LL);
  }
  EXPECT_EQ(a.est_index.front(), 1u);
  // A tighter tolerance than the jitter drops the far ones.
  const Association tight = associate(gt, est, 0.001);
  EXPECT_LT(tight.size(), a.size());
  for (std::size_t i = 0; i < tight.size(); ++i)
    EXPECT_LE(std::llabs(gt[tight.gt_index[i]].t - est[tight.est_index[i]].t), 1'000'000LL);
}

TEST(Associate, EachGroundTruthPoseIsUsedOnce) {
  Trajectory gt, est;
  for (int i = 0; i < 5; ++i) gt.push_back({i * 100'000'000LL, SE3()});  // 10 Hz gt
  // Three estimates all nearest to gt[2] (0.2 s): only the closest one (0.201) keeps it.
  for (Timestamp t : {0LL, 196'000'000LL, 201'000'000LL, 205'000'000LL, 400'000'000LL}) est.push_back({t, SE3()});
  const Association a = associate(gt, est, 0.01);
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a.est_index, (std::vector<std::size_t>{0, 2, 4}));
  EXPECT_EQ(a.gt_index, (std::vector<std::size_t>{0, 2, 4}));
  // An unbounded tolerance matches every estimate to its nearest gt pose, still injectively.
  const Association all = associate(gt, est, 1e12);
  EXPECT_EQ(all.gt_index, (std::vector<std::size_t>{0, 2, 4}));
}

TEST(Evaluate, TooFewAssociatedPosesIsAnInputError) {
  Trajectory gt = straightLine(50);
  Trajectory est = straightLine(50);
  for (auto& p : est) p.t += 3'600'000'000'000LL;  // an hour later: different clock
  try {
    evaluate(gt, est);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("only 0 of 50"), std::string::npos) << e.what();
  }
  EvalOptions bad;
  bad.segment_lengths_m = {-1.0};
  EXPECT_THROW(evaluate(gt, gt, bad), InputError);
  EXPECT_THROW(parseAlignment("umeyama"), InputError);
  EXPECT_EQ(parseAlignment("SIM3"), Alignment::Sim3);
}

TEST(Json, HasTheDocumentedFields) {
  const Trajectory gt = curvedTrajectory();
  const Trajectory est = transformed(gt, SE3(Quat::Identity(), Vec3(0.1, 0, 0)));
  EvalOptions o;
  o.alignment = Alignment::None;
  const EvalResult r = evaluate(gt, est, o);
  const std::string j = toJson(r);
  for (const char* f : {"\"ate_rmse_m\": 0.1", "\"ate_rmse_deg\": 0", "\"ate_percent_of_length\": ", "\"path_length_m\": ",
                        "\"rpe\": [", "\"segment_m\": ", "\"rpe_per_frame\": {", "\"alignment\": {", "\"associated_poses\": 300",
                        "\"ate_mean_m\": ", "\"ate_median_m\": ", "\"ate_max_m\": ", "\"scale\": 1", "\"method\": \"none\""})
    EXPECT_NE(j.find(f), std::string::npos) << f << "\n" << j;
  int depth = 0;
  for (char c : j) {
    depth += (c == '{' || c == '[') - (c == '}' || c == ']');
    ASSERT_GE(depth, 0);
  }
  EXPECT_EQ(depth, 0);
  EXPECT_EQ(j.find("nan"), std::string::npos);
  EXPECT_NE(formatTable(r).find("ATE"), std::string::npos);
}
