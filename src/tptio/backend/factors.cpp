#include "tptio/backend/factors.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <map>

namespace tptio::backend {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// ---------------------------------------------------------------- PoseManifold
bool PoseManifold::Plus(const double* x, const double* delta, double* out) const {
  const Vec3 t = arrayPosition(x) + Vec3(delta[0], delta[1], delta[2]);
  const Quat q = (arrayQuat(x) * so3::expQuat(Vec3(delta[3], delta[4], delta[5]))).normalized();
  poseToArray(t, q, out);
  return true;
}
bool PoseManifold::PlusJacobian(const double*, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.topRows<6>().setIdentity();
  return true;
}
bool PoseManifold::Minus(const double* y, const double* x, double* out) const {
  const Vec3 dt = arrayPosition(y) - arrayPosition(x);
  const Vec3 dq = so3::log(arrayQuat(x).conjugate() * arrayQuat(y));
  for (int k = 0; k < 3; ++k) {
    out[k] = dt[k];
    out[3 + k] = dq[k];
  }
  return true;
}
bool PoseManifold::MinusJacobian(const double*, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.leftCols<6>().setIdentity();
  return true;
}

// ---------------------------------------------------------------- ImuFactor
ImuFactor::ImuFactor(const Preintegration* pre, const Vec3& g_w) : pre_(pre), g_w_(g_w) {
  // Regularize: bias blocks of a very short interval have tiny covariance.
  Mat15 cov = pre->covariance();
  cov.diagonal().array() += 1e-14;
  const double jump = pre->accelBiasJumpSigma();
  if (jump > 0.0) cov.block<3, 3>(kBa, kBa).diagonal().array() += jump * jump;
  const Mat15 info = cov.inverse();
  sqrt_info_ = Eigen::LLT<Mat15>(0.5 * (info + info.transpose())).matrixL().transpose();
}

bool ImuFactor::Evaluate(double const* const* p, double* residuals, double** jacobians) const {
  const Vec3 Pi = arrayPosition(p[0]);
  const Quat Qi = arrayQuat(p[0]);
  const Vec3 Vi(p[1][0], p[1][1], p[1][2]), Bai(p[1][3], p[1][4], p[1][5]),
      Bgi(p[1][6], p[1][7], p[1][8]);
  const Vec3 Pj = arrayPosition(p[2]);
  const Quat Qj = arrayQuat(p[2]);
  const Vec3 Vj(p[3][0], p[3][1], p[3][2]), Baj(p[3][3], p[3][4], p[3][5]),
      Bgj(p[3][6], p[3][7], p[3][8]);

  Eigen::Map<Vec15> r(residuals);
  const Vec15 raw = pre_->residual(Pi, Qi, Vi, Bai, Bgi, Pj, Qj, Vj, Baj, Bgj, g_w_);
  r = sqrt_info_ * raw;
  if (!jacobians) return true;

  const double T = pre_->dt();
  const Mat3 Ri = Qi.toRotationMatrix(), Rj = Qj.toRotationMatrix();
  const Mat3 Rit = Ri.transpose();
  const Mat15& Jb = pre_->jacobian();
  const Mat3 dp_dba = Jb.block<3, 3>(kP, kBa), dp_dbg = Jb.block<3, 3>(kP, kBg);
  const Mat3 dq_dbg = Jb.block<3, 3>(kR, kBg);
  const Mat3 dv_dba = Jb.block<3, 3>(kV, kBa), dv_dbg = Jb.block<3, 3>(kV, kBg);
  const Vec3 rth = raw.segment<3>(kR);
  const Mat3 JrInv = so3::rightJacobianInverse(rth);
  const Quat gc = pre_->correctedGamma(Bgi);
  const Mat3 E = (gc.conjugate() * Qi.conjugate() * Qj).toRotationMatrix();
  const Vec3 phi_bg = dq_dbg * (Bgi - pre_->linearizedBg());

  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 15, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    J.block<3, 3>(kP, 0) = -Rit;
    J.block<3, 3>(kP, 3) = hat(Rit * (Pj - Pi - Vi * T - 0.5 * g_w_ * T * T));
    J.block<3, 3>(kR, 3) = -JrInv * Rj.transpose() * Ri;
    J.block<3, 3>(kV, 3) = hat(Rit * (Vj - Vi - g_w_ * T));
    J = sqrt_info_ * J;
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> J(jacobians[1]);
    J.setZero();
    J.block<3, 3>(kP, 0) = -Rit * T;
    J.block<3, 3>(kP, 3) = -dp_dba;
    J.block<3, 3>(kP, 6) = -dp_dbg;
    J.block<3, 3>(kR, 6) = -JrInv * E.transpose() * so3::rightJacobian(phi_bg) * dq_dbg;
    J.block<3, 3>(kV, 0) = -Rit;
    J.block<3, 3>(kV, 3) = -dv_dba;
    J.block<3, 3>(kV, 6) = -dv_dbg;
    J.block<3, 3>(kBa, 3) = -Mat3::Identity();
    J.block<3, 3>(kBg, 6) = -Mat3::Identity();
    J = sqrt_info_ * J;
  }
  if (jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 15, 7, Eigen::RowMajor>> J(jacobians[2]);
    J.setZero();
    J.block<3, 3>(kP, 0) = Rit;
    J.block<3, 3>(kR, 3) = JrInv;
    J = sqrt_info_ * J;
  }
  if (jacobians[3]) {
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> J(jacobians[3]);
    J.setZero();
    J.block<3, 3>(kV, 0) = Rit;
    J.block<3, 3>(kBa, 3) = Mat3::Identity();
    J.block<3, 3>(kBg, 6) = Mat3::Identity();
    J = sqrt_info_ * J;
  }
  return true;
}

// ---------------------------------------------------------------- ReprojectionFactor
ReprojectionFactor::ReprojectionFactor(const Vec2& xy_i, const Vec2& xy_j, const Vec2& vel_i,
                                       const Vec2& vel_j, double sqrt_info, double td_i, double td_j)
    : xi_(xy_i.x(), xy_i.y(), 1.0),
      xj_(xy_j.x(), xy_j.y(), 1.0),
      vi_(vel_i.x(), vel_i.y(), 0.0),
      vj_(vel_j.x(), vel_j.y(), 0.0),
      sqrt_info_(sqrt_info),
      td_i_(td_i),
      td_j_(td_j) {}

bool ReprojectionFactor::Evaluate(double const* const* p, double* residuals,
                                  double** jacobians) const {
  const Vec3 Pi = arrayPosition(p[0]);
  const Quat Qi = arrayQuat(p[0]);
  const Vec3 Pj = arrayPosition(p[1]);
  const Quat Qj = arrayQuat(p[1]);
  const Vec3 tic = arrayPosition(p[2]);
  const Quat qic = arrayQuat(p[2]);
  const double lambda = p[3][0];
  const double td = p[4][0];

  const Vec3 xi = xi_ - (td - td_i_) * vi_;
  const Vec3 xj = xj_ - (td - td_j_) * vj_;
  const Vec3 p_ci = xi / lambda;
  const Vec3 p_bi = qic * p_ci + tic;
  const Vec3 p_w = Qi * p_bi + Pi;
  const Vec3 p_bj = Qj.conjugate() * (p_w - Pj);
  const Vec3 p_cj = qic.conjugate() * (p_bj - tic);
  const double z = p_cj.z();
  Eigen::Map<Vec2> r(residuals);
  r = sqrt_info_ * (p_cj.head<2>() / z - xj.head<2>());
  if (!jacobians) return true;

  const Mat3 Ri = Qi.toRotationMatrix(), Rj = Qj.toRotationMatrix(), Ric = qic.toRotationMatrix();
  Eigen::Matrix<double, 2, 3> reduce;
  reduce << 1.0 / z, 0.0, -p_cj.x() / (z * z), 0.0, 1.0 / z, -p_cj.y() / (z * z);
  reduce *= sqrt_info_;
  const Mat3 Rcj_w = Ric.transpose() * Rj.transpose();       // world -> camera j
  const Mat3 Rcj_ci = Rcj_w * Ri * Ric;                       // camera i -> camera j

  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[0]);
    Eigen::Matrix<double, 3, 6> d;
    d.leftCols<3>() = Rcj_w;
    d.rightCols<3>() = -Rcj_w * Ri * hat(p_bi);
    J.leftCols<6>() = reduce * d;
    J.col(6).setZero();
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[1]);
    Eigen::Matrix<double, 3, 6> d;
    d.leftCols<3>() = -Rcj_w;
    d.rightCols<3>() = Ric.transpose() * hat(p_bj);
    J.leftCols<6>() = reduce * d;
    J.col(6).setZero();
  }
  if (jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 2, 7, Eigen::RowMajor>> J(jacobians[2]);
    Eigen::Matrix<double, 3, 6> d;
    d.leftCols<3>() = Ric.transpose() * (Rj.transpose() * Ri - Mat3::Identity());
    d.rightCols<3>() = hat(p_cj) - Rcj_ci * hat(p_ci);
    J.leftCols<6>() = reduce * d;
    J.col(6).setZero();
  }
  if (jacobians[3]) {
    Eigen::Map<Vec2> J(jacobians[3]);
    J = reduce * (Rcj_ci * (-xi / (lambda * lambda)));
  }
  if (jacobians[4]) {
    Eigen::Map<Vec2> J(jacobians[4]);
    J = reduce * (Rcj_ci * (-vi_ / lambda)) + sqrt_info_ * vj_.head<2>();
  }
  return true;
}

// ---------------------------------------------------------------- StatePriorFactor
StatePriorFactor::StatePriorFactor(const double* pose0, const double* sb0, const StatePriorSigmas& s)
    : p0_(arrayPosition(pose0)), q0_(arrayQuat(pose0)) {
  for (int i = 0; i < 9; ++i) sb0_[i] = sb0[i];
  w_ << Vec3::Constant(1.0 / s.position), 1.0 / s.tilt, 1.0 / s.tilt, 1.0 / s.yaw,
      Vec3::Constant(1.0 / s.velocity), Vec3::Constant(1.0 / s.accel_bias), Vec3::Constant(1.0 / s.gyro_bias);
}

bool StatePriorFactor::Evaluate(double const* const* p, double* residuals, double** jacobians) const {
  Eigen::Map<Vec15> r(residuals);
  const Vec3 dth = so3::log(q0_.conjugate() * arrayQuat(p[0]));
  const Mat3 R0 = q0_.toRotationMatrix();
  r.segment<3>(0) = arrayPosition(p[0]) - p0_;
  r.segment<3>(3) = R0 * dth;
  for (int i = 0; i < 9; ++i) r[6 + i] = p[1][i] - sb0_[i];
  r = w_.asDiagonal() * r;
  if (!jacobians) return true;
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 15, 7, Eigen::RowMajor>> J(jacobians[0]);
    J.setZero();
    J.block<3, 3>(0, 0).setIdentity();
    J.block<3, 3>(3, 3) = R0 * so3::rightJacobianInverse(dth);
    J = w_.asDiagonal() * J;
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 15, 9, Eigen::RowMajor>> J(jacobians[1]);
    J.setZero();
    J.bottomRows<9>().setIdentity();
    J = w_.asDiagonal() * J;
  }
  return true;
}

// ---------------------------------------------------------------- Marginalization
void MarginalizationInfo::add(ResidualBlockInfo block) { blocks_.push_back(std::move(block)); }

namespace {
// Evaluates one residual block with the loss applied as Ceres does (Triggs correction), so that
// the prior reproduces the robustified curvature at the marginalization point.
void evaluateBlock(const ResidualBlockInfo& b, Eigen::VectorXd* r, std::vector<RowMat>* J) {
  const auto& sizes = b.cost->parameter_block_sizes();
  const int m = b.cost->num_residuals();
  r->resize(m);
  J->resize(sizes.size());
  std::vector<double*> jac(sizes.size());
  for (size_t k = 0; k < sizes.size(); ++k) {
    (*J)[k].resize(m, sizes[k]);
    jac[k] = (*J)[k].data();
  }
  b.cost->Evaluate(b.blocks.data(), r->data(), jac.data());
  if (!b.loss) return;
  const double sq = r->squaredNorm();
  double rho[3];
  b.loss->Evaluate(sq, rho);
  const double sqrt_rho1 = std::sqrt(rho[1]);
  double scale = sqrt_rho1, alpha_sq = 0.0;
  if (sq > 0.0 && rho[2] > 0.0) {
    const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * sq * rho[2] / rho[1]);
    scale = sqrt_rho1 / (1.0 - alpha);
    alpha_sq = alpha / sq;
  }
  for (auto& Jk : *J) Jk = sqrt_rho1 * (Jk - alpha_sq * (*r) * (r->transpose() * Jk));
  *r *= scale;
}
}  // namespace

bool MarginalizationInfo::marginalize() {
  // Order: dropped blocks first, then kept ones (first-seen order).
  std::map<double*, int> size_of;
  std::vector<double*> dropped, kept;
  auto seen = [&](double* a) { return size_of.count(a) > 0; };
  std::map<double*, bool> is_dropped;
  for (const auto& b : blocks_) {
    const auto& sizes = b.cost->parameter_block_sizes();
    for (size_t k = 0; k < b.blocks.size(); ++k) {
      const bool d = std::find(b.drop.begin(), b.drop.end(), static_cast<int>(k)) != b.drop.end();
      if (d) is_dropped[b.blocks[k]] = true;
      if (!seen(b.blocks[k])) size_of[b.blocks[k]] = sizes[k];
    }
  }
  for (const auto& b : blocks_)
    for (double* a : b.blocks) {
      auto& list = is_dropped.count(a) ? dropped : kept;
      if (std::find(list.begin(), list.end(), a) == list.end()) list.push_back(a);
    }
  std::map<double*, int> index;
  int m = 0;
  for (double* a : dropped) {
    index[a] = m;
    m += tangentSize(size_of[a]);
  }
  int n = 0;
  for (double* a : kept) {
    index[a] = m + n;
    n += tangentSize(size_of[a]);
  }
  if (n == 0) return false;

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + n, m + n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(m + n);
  Eigen::VectorXd r;
  std::vector<RowMat> J;
  for (const auto& blk : blocks_) {
    evaluateBlock(blk, &r, &J);
    for (size_t i = 0; i < blk.blocks.size(); ++i) {
      const int ii = index[blk.blocks[i]];
      const int si = tangentSize(static_cast<int>(J[i].cols()));
      const auto Ji = J[i].leftCols(si);
      for (size_t j = i; j < blk.blocks.size(); ++j) {
        const int jj = index[blk.blocks[j]];
        const int sj = tangentSize(static_cast<int>(J[j].cols()));
        const Eigen::MatrixXd Hij = Ji.transpose() * J[j].leftCols(sj);
        H.block(ii, jj, si, sj) += Hij;
        if (j != i) H.block(jj, ii, sj, si) += Hij.transpose();
      }
      b.segment(ii, si) += Ji.transpose() * r;
    }
  }

  // Eliminate the dropped blocks. The inverse depths (1-d blocks coupled to poses only, so
  // their block of H is diagonal) go first, one scalar pivot each; then the rest (the oldest
  // frame's pose and speed-bias) through an eigen-decomposed pseudo-inverse. Same result as
  // the pseudo-inverse of the whole dropped block when it is positive definite, at a fraction
  // of the cost: that block has ~15 + (tracks anchored in the oldest frame) dimensions.
  std::vector<int> scalar, rest;  // dims of the dropped blocks
  for (double* a : dropped) {
    const int i = index[a], s = tangentSize(size_of[a]);
    if (s == 1)
      scalar.push_back(i);
    else
      for (int k = 0; k < s; ++k) rest.push_back(i + k);
  }
  // A 1-d block coupled to another 1-d dropped block goes to the general path.
  std::vector<char> coupled(scalar.size(), 0);
  for (size_t p = 0; p < scalar.size(); ++p)
    for (size_t q = p + 1; q < scalar.size(); ++q)
      if (H(scalar[p], scalar[q]) != 0.0) coupled[p] = coupled[q] = 1;
  std::vector<int> pivots;
  for (size_t p = 0; p < scalar.size(); ++p) (coupled[p] ? rest : pivots).push_back(scalar[p]);
  scalar.swap(pivots);
  const double eps = 1e-8;
  std::vector<int> others = rest;  // the dims that stay after the scalar pivots
  for (int k = m; k < m + n; ++k) others.push_back(k);
  Eigen::MatrixXd Ho = H(others, others);
  Eigen::VectorXd bo = b(others);
  if (!scalar.empty()) {
    const Eigen::MatrixXd U = H(others, scalar);
    Eigen::VectorXd d_inv(static_cast<Eigen::Index>(scalar.size()));
    for (size_t k = 0; k < scalar.size(); ++k) {
      const double d = H(scalar[k], scalar[k]);
      d_inv(static_cast<Eigen::Index>(k)) = d > eps ? 1.0 / d : 0.0;
    }
    const Eigen::MatrixXd UD = U * d_inv.asDiagonal();
    Ho.noalias() -= UD * U.transpose();
    bo.noalias() -= UD * b(scalar);
  }
  const int nr = static_cast<int>(rest.size());
  Eigen::MatrixXd A;
  Eigen::VectorXd bb;
  if (nr > 0) {
    const Eigen::MatrixXd Amm = 0.5 * (Ho.topLeftCorner(nr, nr) + Ho.topLeftCorner(nr, nr).transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Amm);
    const Eigen::VectorXd inv =
        (es.eigenvalues().array() > eps).select(es.eigenvalues().array().inverse(), 0.0);
    const Eigen::MatrixXd Amm_inv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
    const Eigen::MatrixXd Arm_inv = Ho.block(nr, 0, n, nr) * Amm_inv;
    A = Ho.bottomRightCorner(n, n) - Arm_inv * Ho.block(0, nr, nr, n);
    bb = bo.tail(n) - Arm_inv * bo.head(nr);
  } else {
    A = Ho.bottomRightCorner(n, n);
    bb = bo.tail(n);
  }
  setLinearPrior(A, bb);

  kept_ = kept;
  kept_size_.clear();
  kept_tangent_.clear();
  x0_.clear();
  for (double* a : kept) {
    kept_size_.push_back(size_of[a]);
    kept_tangent_.push_back(tangentSize(size_of[a]));
    x0_.emplace_back(a, a + size_of[a]);
  }
  blocks_.clear();  // releases the cost functions; only the linear prior remains
  return true;
}

bool MarginalizationInfo::addRandomWalk(const double* block, double variance) {
  if (!(variance > 0.0)) return false;
  int idx = 0, at = -1;
  for (size_t k = 0; k < kept_.size(); ++k) {
    if (kept_[k] == block && kept_tangent_[k] == 1) at = idx;
    idx += kept_tangent_[k];
  }
  if (at < 0 || J0_.cols() != idx) return false;
  // Prior cost ||r0 + J0 dx||^2 = dx^T H dx + 2 b^T dx + const. Augment with the step factor
  // w (x_new - x_old)^2 and eliminate x_old (its column `at`); x_new takes its place.
  Eigen::MatrixXd H = J0_.transpose() * J0_;
  Eigen::VectorXd b = J0_.transpose() * r0_;
  const double w = 1.0 / variance;
  const double D = H(at, at) + w;
  const Eigen::VectorXd h = H.col(at);  // couplings of x_old (h(at) = H_bb)
  const double bt = b(at);
  Eigen::MatrixXd Hn = H - h * h.transpose() / D;
  Eigen::VectorXd bn = b - h * (bt / D);
  // x_new's row: coupled to the others through x_old only.
  Hn.col(at) = h * (w / D);
  Hn.row(at) = Hn.col(at).transpose();
  Hn(at, at) = w - w * w / D;
  bn(at) = w * bt / D;
  setLinearPrior(Hn, bn);
  return true;
}

bool MarginalizationInfo::scaleCoordinates(const Eigen::VectorXd& d) {
  if (d.size() != J0_.cols()) return false;
  J0_ = J0_ * d.asDiagonal();  // (J0 D)^T (J0 D) = D H D, (J0 D)^T r0 = D b
  return true;
}

void MarginalizationInfo::setLinearPrior(Eigen::MatrixXd H, const Eigen::VectorXd& b) {
  H = 0.5 * (H + H.transpose());
  // H = P^T L D L^T P (LDL^T with diagonal pivoting: stable for a positive semi-definite H, whose
  // pivots then keep |L_ij| <= 1; the gauge directions end as pivots <= eps, dropped). Then
  // J0 = D^1/2 L^T P and r0 = D^-1/2 L^-1 P b. VINS-Mono takes an eigen-decomposition instead:
  // the same J0^T J0 = H up to rounding; 150 dims, this function's work: 0.8 vs 2.5 ms.
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(H);
  const double eps = 1e-8;
  const Eigen::ArrayXd d = ldlt.vectorD().array();
  const Eigen::ArrayXd s = (d > eps).select(d.max(eps).sqrt(), 0.0);
  const Eigen::ArrayXd s_inv = (d > eps).select(d.max(eps).sqrt().inverse(), 0.0);
  const Eigen::MatrixXd U = ldlt.matrixU();
  J0_ = s.matrix().asDiagonal() * (U * ldlt.transpositionsP().transpose());  // columns permuted: L^T P
  Eigen::VectorXd Pb = ldlt.transpositionsP() * b;
  ldlt.matrixL().solveInPlace(Pb);
  r0_ = s_inv.matrix().asDiagonal() * Pb;
}

void MarginalizationInfo::remap(const std::unordered_map<double*, double*>& shift) {
  for (double*& a : kept_) {
    auto it = shift.find(a);
    if (it != shift.end()) a = it->second;
  }
}

MarginalizationFactor::MarginalizationFactor(std::shared_ptr<const MarginalizationInfo> info)
    : info_(std::move(info)) {
  for (int s : info_->keptSizes()) mutable_parameter_block_sizes()->push_back(s);
  set_num_residuals(static_cast<int>(info_->residual().size()));
}

bool MarginalizationFactor::Evaluate(double const* const* p, double* residuals,
                                     double** jacobians) const {
  const int n = static_cast<int>(info_->residual().size());
  const auto& sizes = info_->keptSizes();
  Eigen::VectorXd dx(n);
  std::vector<Mat3> jr_inv(sizes.size(), Mat3::Identity());
  int idx = 0;
  for (size_t k = 0; k < sizes.size(); ++k) {
    const auto& x0 = info_->linearizationPoint()[k];
    if (sizes[k] == kPoseSize) {
      dx.segment<3>(idx) = arrayPosition(p[k]) - arrayPosition(x0.data());
      const Vec3 dth = so3::log(arrayQuat(x0.data()).conjugate() * arrayQuat(p[k]));
      dx.segment<3>(idx + 3) = dth;
      jr_inv[k] = so3::rightJacobianInverse(dth);
      idx += 6;
    } else {
      for (int i = 0; i < sizes[k]; ++i) dx[idx + i] = p[k][i] - x0[i];
      idx += sizes[k];
    }
  }
  Eigen::Map<Eigen::VectorXd> r(residuals, n);
  r = info_->residual() + info_->jacobian() * dx;
  if (!jacobians) return true;
  idx = 0;
  for (size_t k = 0; k < sizes.size(); ++k) {
    const int t = tangentSize(sizes[k]);
    if (jacobians[k]) {
      Eigen::Map<RowMat> J(jacobians[k], n, sizes[k]);
      J.setZero();
      J.leftCols(t) = info_->jacobian().middleCols(idx, t);
      if (sizes[k] == kPoseSize) J.middleCols(3, 3) = J.middleCols(3, 3).eval() * jr_inv[k];
    }
    idx += t;
  }
  return true;
}

}  // namespace tptio::backend
