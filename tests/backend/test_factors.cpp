#include <gtest/gtest.h>

#include <map>
#include <random>

#include "synthetic.h"
#include "tptio/backend/factors.h"

using namespace tptio;
using namespace tptio::backend;
using tptio::testing::AnalyticTrajectory;
using tptio::testing::makeImu;

namespace {

// Numeric Jacobian of a cost function w.r.t. each block's tangent (PoseManifold for 7-blocks),
// compared with the analytic one (first tangent-size columns).
void checkJacobians(const ceres::CostFunction& f, std::vector<std::vector<double>> x, double tol) {
  const int m = f.num_residuals();
  const auto& sizes = f.parameter_block_sizes();
  std::vector<const double*> ptr(x.size());
  auto refresh = [&] {
    for (size_t k = 0; k < x.size(); ++k) ptr[k] = x[k].data();
  };
  refresh();
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(sizes.size());
  std::vector<double*> jp(sizes.size());
  for (size_t k = 0; k < sizes.size(); ++k) {
    J[k].resize(m, sizes[k]);
    jp[k] = J[k].data();
  }
  Eigen::VectorXd r(m);
  ASSERT_TRUE(f.Evaluate(ptr.data(), r.data(), jp.data()));
  PoseManifold pm;
  const double h = 1e-6;
  for (size_t k = 0; k < sizes.size(); ++k) {
    const int t = tangentSize(sizes[k]);
    const std::vector<double> x0 = x[k];
    for (int d = 0; d < t; ++d) {
      Eigen::VectorXd rp(m), rm(m);
      for (int s : {1, -1}) {
        std::vector<double> delta(t, 0.0);
        delta[d] = s * h;
        if (sizes[k] == kPoseSize) {
          pm.Plus(x0.data(), delta.data(), x[k].data());
        } else {
          x[k] = x0;
          x[k][d] += s * h;
        }
        refresh();
        f.Evaluate(ptr.data(), (s > 0 ? rp : rm).data(), nullptr);
      }
      x[k] = x0;
      refresh();
      const Eigen::VectorXd num = (rp - rm) / (2 * h);
      EXPECT_LT((num - J[k].col(d)).norm(), tol * (1.0 + num.norm()))
          << "block " << k << " dim " << d << "\nnum " << num.transpose() << "\nana "
          << J[k].col(d).transpose();
    }
    if (sizes[k] == kPoseSize) EXPECT_EQ(J[k].col(6).norm(), 0.0);
  }
}

std::vector<double> pose(const Vec3& p, const Quat& q) {
  std::vector<double> a(7);
  poseToArray(p, q, a.data());
  return a;
}
std::vector<double> speedBias(const Vec3& v, const Vec3& ba, const Vec3& bg) {
  return {v.x(), v.y(), v.z(), ba.x(), ba.y(), ba.z(), bg.x(), bg.y(), bg.z()};
}
}  // namespace

TEST(PoseManifold, PlusMinusRoundTrip) {
  PoseManifold m;
  const auto x = pose(Vec3(1, 2, 3), Quat(Eigen::AngleAxisd(0.7, Vec3(1, 2, 0).normalized())));
  const double d[6] = {0.1, -0.2, 0.3, 0.05, -0.1, 0.2};
  double y[7], back[6];
  m.Plus(x.data(), d, y);
  m.Minus(y, x.data(), back);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(back[i], d[i], 1e-12);
  EXPECT_NEAR(arrayQuat(y).norm(), 1.0, 1e-12);
}

TEST(ImuFactor, JacobiansMatchNumeric) {
  AnalyticTrajectory tr;
  const auto imu = makeImu(tr, 0.0, 0.8, 200.0);
  const Vec3 ba0(0.05, -0.02, 0.1), bg0(0.01, 0.02, -0.01);
  Preintegration pre(imu.front(), ba0, bg0, ImuNoise{});
  for (size_t k = 1; k < imu.size(); ++k) pre.push(imu[k]);
  ImuFactor f(&pre, Vec3(0, 0, -9.81));
  // States perturbed away from the truth so that every residual term is non-zero.
  std::vector<std::vector<double>> x = {
      pose(tr.pos(0.0), tr.q(0.0)),
      speedBias(tr.vel(0.0) + Vec3(0.1, 0, -0.1), ba0 + Vec3(0.02, 0.01, 0), bg0 + Vec3(0.003, -0.002, 0.001)),
      pose(tr.pos(0.8) + Vec3(0.05, -0.1, 0.02), tr.q(0.8) * so3::expQuat(Vec3(0.05, 0.1, -0.05))),
      speedBias(tr.vel(0.8), ba0 + Vec3(0.01, 0, 0), bg0 + Vec3(0, 0.001, 0))};
  checkJacobians(f, x, 1e-5);
}

TEST(ReprojectionFactor, JacobiansMatchNumeric) {
  const Vec2 xi(0.1, -0.2), xj(0.15, -0.1), vi(0.3, -0.1), vj(-0.2, 0.4);
  // Non-zero state-time shifts: the residual depends on td - td_i and td - td_j.
  ReprojectionFactor f(xi, xj, vi, vj, 460.0 / 1.5, -0.007, 0.003);
  std::vector<std::vector<double>> x = {
      pose(Vec3(0.1, 0.2, 0.3), Quat(Eigen::AngleAxisd(0.3, Vec3(0, 0, 1)))),
      pose(Vec3(0.4, 0.1, 0.2), Quat(Eigen::AngleAxisd(0.4, Vec3(0.2, 0.1, 1).normalized()))),
      pose(Vec3(0.05, -0.02, 0.01), Quat(Eigen::AngleAxisd(1.5, Vec3(1, -1, 1).normalized()))),
      {0.25},
      {0.004}};
  checkJacobians(f, x, 1e-5);
}

TEST(ScalarPriorFactor, ResidualAndJacobian) {
  const ScalarPriorFactor f(0.2, 0.05);
  const double lambda = 0.3;
  const double* params[] = {&lambda};
  double r = 0.0;
  ASSERT_TRUE(f.Evaluate(params, &r, nullptr));
  EXPECT_NEAR(r, (0.3 - 0.2) / 0.05, 1e-12);
  checkJacobians(f, {{0.3}}, 1e-8);
}

TEST(ReprojectionFactor, ZeroAtTruth) {
  const SE3 T_w_bi(Quat(Eigen::AngleAxisd(0.3, Vec3::UnitZ())), Vec3(0.1, 0.2, 0.3));
  const SE3 T_w_bj(Quat(Eigen::AngleAxisd(-0.2, Vec3::UnitY())), Vec3(0.5, -0.1, 0.2));
  const SE3 T_i_c(Quat(Eigen::AngleAxisd(1.2, Vec3(1, 1, 0).normalized())), Vec3(0.05, 0.0, 0.02));
  const Vec3 p_w = T_w_bi * (T_i_c * Vec3(0.3, -0.2, 4.0));
  const Vec3 p_ci = (T_w_bi * T_i_c).inverse() * p_w, p_cj = (T_w_bj * T_i_c).inverse() * p_w;
  ReprojectionFactor f(p_ci.head<2>() / p_ci.z(), p_cj.head<2>() / p_cj.z(), Vec2::Zero(), Vec2::Zero(), 300.0);
  auto a = pose(T_w_bi.t, T_w_bi.q), b = pose(T_w_bj.t, T_w_bj.q), c = pose(T_i_c.t, T_i_c.q);
  double lambda = 1.0 / p_ci.z(), td = 0.0;
  const double* p[5] = {a.data(), b.data(), c.data(), &lambda, &td};
  Vec2 r;
  f.Evaluate(p, r.data(), nullptr);
  EXPECT_LT(r.norm(), 1e-9);
}

TEST(ReprojectionFactor, StateTimeShiftCancelsTheOffset) {
  // Frames whose states were placed at image time + td_k: when the estimate td equals td_k the
  // observations are used as they are; the residual equals that of td - td_k with zero shifts.
  const Vec2 xi(0.1, -0.2), xj(0.15, -0.1), vi(0.3, -0.1), vj(-0.2, 0.4);
  auto a = pose(Vec3(0.1, 0.2, 0.3), Quat(Eigen::AngleAxisd(0.3, Vec3(0, 0, 1))));
  auto b = pose(Vec3(0.4, 0.1, 0.2), Quat(Eigen::AngleAxisd(0.4, Vec3(0.2, 0.1, 1).normalized())));
  auto c = pose(Vec3(0.05, -0.02, 0.01), Quat(Eigen::AngleAxisd(1.5, Vec3(1, -1, 1).normalized())));
  double lambda = 0.25;
  auto eval = [&](const ReprojectionFactor& f, double td) {
    const double* p[5] = {a.data(), b.data(), c.data(), &lambda, &td};
    Vec2 r;
    f.Evaluate(p, r.data(), nullptr);
    return r;
  };
  const ReprojectionFactor shifted(xi, xj, vi, vj, 300.0, -0.02, -0.02), plain(xi, xj, vi, vj, 300.0);
  EXPECT_LT((eval(shifted, -0.02) - eval(plain, 0.0)).norm(), 1e-12);
  EXPECT_LT((eval(shifted, -0.015) - eval(plain, 0.005)).norm(), 1e-12);
  EXPECT_GT((eval(shifted, -0.015) - eval(plain, 0.0)).norm(), 1e-3);
}

namespace {
// r = A x - b on Euclidean blocks: a linear Gaussian factor for the marginalization test.
class LinearFactor : public ceres::CostFunction {
 public:
  LinearFactor(std::vector<Eigen::MatrixXd> A, Eigen::VectorXd b) : A_(std::move(A)), b_(std::move(b)) {
    for (const auto& a : A_) mutable_parameter_block_sizes()->push_back(static_cast<int>(a.cols()));
    set_num_residuals(static_cast<int>(b_.size()));
  }
  bool Evaluate(double const* const* p, double* res, double** jac) const override {
    Eigen::Map<Eigen::VectorXd> r(res, b_.size());
    r = -b_;
    for (size_t k = 0; k < A_.size(); ++k) {
      r += A_[k] * Eigen::Map<const Eigen::VectorXd>(p[k], A_[k].cols());
      if (jac && jac[k])
        Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            jac[k], b_.size(), A_[k].cols()) = A_[k];
    }
    return true;
  }

 private:
  std::vector<Eigen::MatrixXd> A_;
  Eigen::VectorXd b_;
};
}  // namespace

namespace {
Eigen::MatrixXd randomMatrix(std::mt19937& rng, int rows, int cols) {
  std::normal_distribution<double> N(0, 1);
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) m(i, j) = N(rng);
  return m;
}
}  // namespace

TEST(Marginalization, LinearProblemMarginalizeThenSolveEqualsJointSolve) {
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0, 1);
  auto randM = [&](int r, int c) { return randomMatrix(rng, r, c); };
  // Blocks x0 (3, to be marginalized), x1 (2), x2 (4), x3 (1, kept, not touching x0).
  const std::vector<int> dims = {3, 2, 4, 1};
  struct F {
    std::vector<int> blocks;
    std::shared_ptr<LinearFactor> f;
  };
  std::vector<F> factors;
  auto addF = [&](std::vector<int> blocks, int rows) {
    std::vector<Eigen::MatrixXd> A;
    for (int b : blocks) A.push_back(randM(rows, dims[b]));
    factors.push_back({blocks, std::make_shared<LinearFactor>(A, randM(rows, 1).col(0))});
  };
  addF({0}, 3);
  addF({0, 1}, 4);
  addF({0, 2}, 5);
  addF({1, 2}, 4);
  addF({2, 3}, 3);
  addF({1, 3}, 2);

  auto solve = [&](std::vector<std::vector<double>>& x, bool with_x0,
                   std::shared_ptr<MarginalizationInfo> prior) {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    for (const auto& f : factors) {
      if (!with_x0 && f.blocks[0] == 0) continue;
      std::vector<double*> ps;
      for (int b : f.blocks) ps.push_back(x[b].data());
      problem.AddResidualBlock(f.f.get(), nullptr, ps);
    }
    std::unique_ptr<MarginalizationFactor> mf;
    if (prior) {
      mf = std::make_unique<MarginalizationFactor>(prior);
      problem.AddResidualBlock(mf.get(), nullptr, prior->keptBlocks());
    }
    ceres::Solver::Options opt;
    opt.max_num_iterations = 10;
    opt.function_tolerance = 1e-16;
    opt.gradient_tolerance = 1e-16;
    opt.parameter_tolerance = 1e-16;
    ceres::Solver::Summary s;
    ceres::Solve(opt, &problem, &s);
  };

  std::vector<std::vector<double>> joint;
  for (int d : dims) joint.emplace_back(d, 0.0);
  solve(joint, true, nullptr);

  // Marginalize x0 at an arbitrary linearization point (exact for a linear problem).
  std::vector<std::vector<double>> x;
  for (int d : dims) {
    std::vector<double> v(d);
    for (auto& e : v) e = N(rng);
    x.push_back(v);
  }
  auto info = std::make_shared<MarginalizationInfo>();
  for (const auto& f : factors) {
    if (f.blocks[0] != 0) continue;
    ResidualBlockInfo rb;
    rb.cost = std::shared_ptr<ceres::CostFunction>(f.f.get(), [](ceres::CostFunction*) {});
    for (int b : f.blocks) rb.blocks.push_back(x[b].data());
    rb.drop = {0};
    info->add(rb);
  }
  ASSERT_TRUE(info->marginalize());
  EXPECT_EQ(info->keptBlocks().size(), 2u);  // x1, x2
  solve(x, false, info);
  for (int b = 1; b < 4; ++b)
    for (int i = 0; i < dims[b]; ++i) EXPECT_NEAR(x[b][i], joint[b][i], 1e-9) << b << "," << i;
}

TEST(Marginalization, PriorInformationEqualsSchurComplementOnPoses) {
  // Nonlinear factors (IMU + reprojections of features anchored in frame 0): the prior's
  // information equals the Schur complement of the joint Gauss-Newton Hessian, assembled here
  // independently, and the prior factor's Jacobians match numeric ones.
  AnalyticTrajectory tr;
  const auto imu = makeImu(tr, 0.0, 0.5, 200.0);
  Preintegration pre(imu.front(), Vec3::Zero(), Vec3::Zero(), ImuNoise{});
  for (size_t k = 1; k < imu.size(); ++k) pre.push(imu[k]);
  auto p0 = pose(tr.pos(0.0), tr.q(0.0)), p1 = pose(tr.pos(0.5) + Vec3(0.01, 0, 0), tr.q(0.5));
  auto s0 = speedBias(tr.vel(0.0), Vec3::Zero(), Vec3::Zero()), s1 = speedBias(tr.vel(0.5), Vec3::Zero(), Vec3::Zero());
  auto ex = pose(Vec3(0.02, 0, 0), Quat(Eigen::AngleAxisd(M_PI / 2, Vec3::UnitX())));
  std::vector<double> td = {0.0};
  const int nf = 6;
  std::vector<std::vector<double>> lambda(nf, std::vector<double>(1));
  MarginalizationInfo info;
  std::vector<std::shared_ptr<ceres::CostFunction>> costs;
  std::vector<std::vector<double*>> blocks;
  {
    ResidualBlockInfo rb;
    rb.cost = std::make_shared<ImuFactor>(&pre, Vec3(0, 0, -9.81));
    rb.blocks = {p0.data(), s0.data(), p1.data(), s1.data()};
    rb.drop = {0, 1};
    costs.push_back(rb.cost);
    blocks.push_back(rb.blocks);
    info.add(rb);
  }
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(-0.4, 0.4);
  for (int k = 0; k < nf; ++k) {
    lambda[k][0] = 1.0 / (3.0 + k);
    const Vec2 xi(U(rng), U(rng));
    const Vec2 xj = xi + Vec2(U(rng), U(rng)) * 0.1;
    ResidualBlockInfo rb;
    rb.cost = std::make_shared<ReprojectionFactor>(xi, xj, Vec2::Zero(), Vec2::Zero(), 300.0);
    rb.blocks = {p0.data(), p1.data(), ex.data(), lambda[k].data(), td.data()};
    rb.drop = {0, 3};
    costs.push_back(rb.cost);
    blocks.push_back(rb.blocks);
    info.add(rb);
  }
  // Column layout: p0(6) s0(9) lambda(nf) | p1(6) s1(9) ex(6) td(1).
  std::map<const double*, std::pair<int, int>> col = {
      {p0.data(), {0, 6}}, {s0.data(), {6, 9}}, {p1.data(), {15 + nf, 6}}, {s1.data(), {21 + nf, 9}},
      {ex.data(), {30 + nf, 6}}, {td.data(), {36 + nf, 1}}};
  for (int k = 0; k < nf; ++k) col[lambda[k].data()] = {15 + k, 1};
  const int dim = 37 + nf, m = 15 + nf;
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
  for (size_t c = 0; c < costs.size(); ++c) {
    const auto& sizes = costs[c]->parameter_block_sizes();
    const int rows = costs[c]->num_residuals();
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> Jb(sizes.size());
    std::vector<double*> jp;
    for (size_t k = 0; k < sizes.size(); ++k) {
      Jb[k].resize(rows, sizes[k]);
      jp.push_back(Jb[k].data());
    }
    Eigen::VectorXd r(rows);
    costs[c]->Evaluate(blocks[c].data(), r.data(), jp.data());
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, dim);
    for (size_t k = 0; k < sizes.size(); ++k) {
      const auto [c0, w] = col[blocks[c][k]];
      J.middleCols(c0, w) = Jb[k].leftCols(w);
    }
    H += J.transpose() * J;
  }
  const Eigen::MatrixXd S = H.bottomRightCorner(dim - m, dim - m) -
                            H.block(m, 0, dim - m, m) *
                                H.topLeftCorner(m, m).completeOrthogonalDecomposition().pseudoInverse() *
                                H.block(0, m, m, dim - m);
  ASSERT_TRUE(info.marginalize());
  ASSERT_EQ(info.keptBlocks().size(), 4u);
  EXPECT_EQ(info.keptBlocks()[0], p1.data());
  EXPECT_LT((info.information() - S).norm(), 1e-6 * S.norm());
  EXPECT_GT(S.norm(), 1.0);
  MarginalizationFactor mf(std::make_shared<MarginalizationInfo>(info));
  auto p1b = p1;  // evaluate away from the linearization point
  p1b[0] += 0.05;
  p1b[3] += 0.02;
  const Quat qn = arrayQuat(p1b.data());
  poseToArray(arrayPosition(p1b.data()), qn, p1b.data());
  checkJacobians(mf, {p1b, s1, ex, td}, 1e-5);
}

namespace {
// Information matrix of a linear least-squares problem in the given column layout.
Eigen::MatrixXd jointInformation(const std::vector<std::pair<std::vector<int>, std::vector<Eigen::MatrixXd>>>& fs,
                                 const std::vector<int>& offset, int dim) {
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, dim);
  for (const auto& [blocks, A] : fs)
    for (size_t i = 0; i < blocks.size(); ++i)
      for (size_t j = 0; j < blocks.size(); ++j)
        H.block(offset[blocks[i]], offset[blocks[j]], A[i].cols(), A[j].cols()) += A[i].transpose() * A[j];
  return H;
}
}  // namespace

TEST(Marginalization, ScalarDepthPivotsEqualTheFullSchurComplement) {
  // Dropped: x0 (3, a frame) and 1-d "depths" z0..z3 coupled to x0 and the kept x1 (2), x2 (4)
  // but not to each other (marginalize() pivots them as scalars), plus z4, z5 coupled to each
  // other (the general path). The prior's information must equal the Schur complement of the
  // joint information, and scaleCoordinates(d) must give D H D.
  std::mt19937 rng(11);
  std::normal_distribution<double> N(0, 1);
  auto randM = [&](int r, int c) { return randomMatrix(rng, r, c); };
  // block ids: 0 x0 (3), 1..6 z0..z5 (1), 7 x1 (2), 8 x2 (4)
  const std::vector<int> dims = {3, 1, 1, 1, 1, 1, 1, 2, 4};
  std::vector<std::pair<std::vector<int>, std::vector<Eigen::MatrixXd>>> fs;
  auto addF = [&](std::vector<int> blocks, int rows) {
    std::vector<Eigen::MatrixXd> A;
    for (int b : blocks) A.push_back(randM(rows, dims[b]));
    fs.emplace_back(blocks, A);
  };
  addF({0}, 3);
  addF({0, 7}, 4);
  for (int z = 1; z <= 4; ++z) addF({0, z, z % 2 ? 7 : 8}, 2);
  addF({5, 6, 8}, 3);
  addF({0, 5}, 2);
  addF({7, 8}, 6);
  std::vector<std::vector<double>> x;
  for (int d : dims) x.emplace_back(d, 0.5);
  MarginalizationInfo info;
  std::vector<std::shared_ptr<ceres::CostFunction>> keep;
  for (const auto& [blocks, A] : fs) {
    bool touches_dropped = false;
    for (int b : blocks) touches_dropped = touches_dropped || b <= 6;
    if (!touches_dropped) continue;
    ResidualBlockInfo rb;
    rb.cost = std::make_shared<LinearFactor>(A, randM(A[0].rows(), 1).col(0));
    for (size_t k = 0; k < blocks.size(); ++k) {
      rb.blocks.push_back(x[blocks[k]].data());
      if (blocks[k] <= 6) rb.drop.push_back(static_cast<int>(k));
    }
    info.add(rb);
  }
  ASSERT_TRUE(info.marginalize());
  ASSERT_EQ(info.keptBlocks().size(), 2u);
  // Expected: Schur complement over the factors that touch a dropped block, in the kept order.
  std::vector<std::pair<std::vector<int>, std::vector<Eigen::MatrixXd>>> touching;
  for (const auto& f : fs) {
    bool t = false;
    for (int b : f.first) t = t || b <= 6;
    if (t) touching.push_back(f);
  }
  std::vector<int> offset(dims.size());
  int o = 0;
  for (size_t b = 0; b < dims.size(); ++b) {
    offset[b] = o;
    o += dims[b];
  }
  const Eigen::MatrixXd H = jointInformation(touching, offset, o);
  const int m = 9, n = 6;
  Eigen::MatrixXd S = H.bottomRightCorner(n, n) - H.block(m, 0, n, m) * H.topLeftCorner(m, m).inverse() * H.block(0, m, m, n);
  // kept order in the prior: first seen (x1 then x2)
  ASSERT_EQ(info.keptBlocks()[0], x[7].data());
  EXPECT_LT((info.information() - S).norm(), 1e-8 * S.norm());
  Eigen::VectorXd d(n);
  d << 0.5, 1.0, 0.3, 1.0, 1.0, 2.0;
  ASSERT_TRUE(info.scaleCoordinates(d));
  EXPECT_LT((info.information() - d.asDiagonal() * S * d.asDiagonal()).norm(), 1e-8 * S.norm());
  EXPECT_FALSE(info.scaleCoordinates(Eigen::VectorXd::Ones(n + 1)));
}
