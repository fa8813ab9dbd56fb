// UUB bound, MODEL.md §9.
#include <slung/sim/uub.hpp>
#include <slung/sim/run.hpp>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace slung::uub {

GraphLemma graph_lemma(const Eigen::MatrixXd& L_tilde) {
  const Eigen::Index n = L_tilde.rows();
  if (n == 0 || L_tilde.cols() != n) throw std::invalid_argument("graph_lemma: L̃ must be square");
  Eigen::FullPivLU<Eigen::MatrixXd> lu(L_tilde);
  if (!lu.isInvertible()) throw std::invalid_argument("graph_lemma: L̃ is singular");
  GraphLemma out;
  out.q = lu.solve(Eigen::VectorXd::Ones(n));
  out.q_min = out.q.minCoeff();
  out.P = out.q.cwiseInverse().asDiagonal();
  out.Q = out.P * L_tilde + L_tilde.transpose() * out.P;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(out.Q, Eigen::EigenvaluesOnly);
  out.sigma_Q = es.eigenvalues()(0);
  return out;
}

Bound compute_bound(const GraphMatrices& g, double k, double rho, double delta, int n_basis,
                    const Inputs& in) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Bound b;
  b.lemma = graph_lemma(g.L_tilde);
  b.sigma_P_bar = b.lemma.P.diagonal().maxCoeff();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_a(g.A);
  b.sigma_A_bar = svd_a.singularValues()(0);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd_l(g.L_tilde);
  b.sigma_L_bar = svd_l.singularValues()(0);
  b.sigma_min_L = svd_l.singularValues()(svd_l.singularValues().size() - 1);
  b.sigma_D = (g.degree + g.b).minCoeff();
  b.nabla_m = std::sqrt(static_cast<double>(n_basis));
  b.gamma = 0.5 * b.nabla_m * b.sigma_P_bar * b.sigma_A_bar;
  const double sQ = b.lemma.sigma_Q;
  b.k_min = sQ > 0 ? (2.0 / sQ) * (1.0 / rho + rho) : std::numeric_limits<double>::infinity();
  const double pa = b.sigma_P_bar * b.sigma_A_bar;
  b.c12 = 0.5 * (1.0 + pa * rho * rho / b.sigma_D);
  b.c22 = 0.5 * k * sQ - pa * rho / b.sigma_D;
  b.C << rho, -b.c12, 0.0,
         -b.c12, b.c22, -b.gamma,
         0.0, -b.gamma, delta;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(b.C, Eigen::EigenvaluesOnly);
  b.lambda_min_C = es.eigenvalues()(0);
  b.T_Z = in.ds_z + in.eps_z + in.h_z;
  b.c << 0.0, b.sigma_P_bar * b.sigma_L_bar * b.T_Z, delta * in.m_z;
  b.cond_lambda = b.lambda_min_C > 0.0;
  b.cond_delta = delta > b.gamma;
  b.cond_k = k >= b.k_min;
  b.B_s = b.cond_lambda ? b.c.norm() / b.lambda_min_C : nan;
  b.B_37 = b.cond_delta ? (b.T_Z * b.sigma_P_bar * b.sigma_L_bar + delta * in.m_z) / (delta - b.gamma) : nan;
  b.phi_bound = b.B_s / b.sigma_min_L;
  return b;
}

}  // namespace slung::uub

namespace slung {
namespace {

// The single list of UUB columns: f(name, unit, description, value).
template <class F>
void emit_uub(F&& f, const uub::Bound& b, const uub::Inputs& in, double k, double rho, double delta,
              const uub::Measured& m) {
  auto flag = [](bool v) { return v ? 1.0 : 0.0; };
  f("k", "1/s", "position gain k used by the bound", k);
  f("rho", "1/s", "gain rho used by the bound", rho);
  f("delta", "1", "sigma-modification gain delta used by the bound", delta);
  f("q_min", "1", "min_i q_i, q = L_tilde^-1 1 (must be > 0)", b.lemma.q_min);
  f("sigma_Q", "1", "lambda_min(Q), Q = P L_tilde + L_tilde^T P (must be > 0)", b.lemma.sigma_Q);
  f("sigma_P_bar", "1", "max_i p_i = max 1/q_i", b.sigma_P_bar);
  f("sigma_A_bar", "1", "sigma_max(A)", b.sigma_A_bar);
  f("sigma_L_bar", "1", "sigma_max(L_tilde)", b.sigma_L_bar);
  f("sigma_min_L", "1", "sigma_min(L_tilde) (Lemma 9)", b.sigma_min_L);
  f("sigma_D", "1", "min_i (d_i + b_i)", b.sigma_D);
  f("nabla_m", "1", "sqrt(m + bias), bound of |phi(z)|", b.nabla_m);
  f("gamma", "1", "0.5 nabla_m sigma_P_bar sigma_A_bar", b.gamma);
  f("k_min", "1/s", "(2/sigma_Q)(1/rho + rho), the paper's gain condition", b.k_min);
  f("c12", "1", "off-diagonal entry of C", b.c12);
  f("c22", "1", "middle diagonal entry of C", b.c22);
  f("lambda_min_C", "1", "smallest eigenvalue of C", b.lambda_min_C);
  f("cond_lambda_C", "1", "1 if lambda_min(C) > 0", flag(b.cond_lambda));
  f("cond_delta_gt_gamma", "1", "1 if delta > gamma", flag(b.cond_delta));
  f("cond_k_ge_k_min", "1", "1 if k >= k_min", flag(b.cond_k));
  f("conditions_hold", "1", "1 if all three conditions hold (and q > 0, Q > 0)", flag(b.conditions_hold()));
  f("Ds_Z", "m/s^2", "bound on |F_cable,i|/m_q", in.ds_z);
  f("Ds_Z_measured", "1", "1 if Ds_Z was measured (auto) from the trajectory", flag(in.ds_z_measured));
  f("eps_Z", "m/s^2", "NN approximation error bound (given)", in.eps_z);
  f("H_Z", "m/s^2", "bound on |a_r|", in.h_z);
  f("H_Z_measured", "1", "1 if H_Z was measured (auto) from the reference", flag(in.h_z_measured));
  f("M_Z", "1", "bound on the ideal weights |M_i|_F", in.m_z);
  f("M_Z_measured", "1", "1 if M_Z was measured (auto) as max |M_hat_i|_F", flag(in.m_z_measured));
  f("T_Z", "m/s^2", "Ds_Z + eps_Z + H_Z", b.T_Z);
  f("c_norm", "1", "|c|, c = (0, sigma_P_bar sigma_L_bar T_Z, delta M_Z)", b.c.norm());
  f("B_s", "1", "ultimate bound |c| / lambda_min(C) on (|e1|, |r|, |M_tilde|) (eq. 36; NaN if lambda_min(C) <= 0)", b.B_s);
  f("B_37", "1", "the paper's closed form (eq. 37), (T_Z sigma_P_bar sigma_L_bar + delta M_Z)/(delta - gamma); NaN if delta <= gamma",
    b.B_37);
  f("phi_bound", "m", "bound on the stacked |phi|: B_s / sigma_min(L_tilde) (Lemma 9)", b.phi_bound);
  f("e1_settled_max", "m", "measured max of the stacked |e1| in the settled window", m.e1);
  f("r_settled_max", "m/s", "measured max of the stacked |r| in the settled window", m.r);
  f("phi_settled_max", "m", "measured max of the stacked |phi| in the settled window", m.phi);
  f("ratio_e1_B_s", "1", "e1_settled_max / B_s (> 1 contradicts the bound when the conditions hold)", m.e1 / b.B_s);
  f("ratio_r_B_s", "1", "r_settled_max / B_s", m.r / b.B_s);
  f("ratio_phi_bound", "1", "phi_settled_max / phi_bound", m.phi / b.phi_bound);
  f("ratio_e1_B_37", "1", "e1_settled_max / B_37", m.e1 / b.B_37);
  f("ratio_r_B_37", "1", "r_settled_max / B_37", m.r / b.B_37);
}

}  // namespace

std::vector<double> uub::uub_values(const Bound& b, const Inputs& in, double k, double rho, double delta,
                                    const Measured& m) {
  std::vector<double> v;
  v.reserve(48);
  emit_uub([&](const char*, const char*, const char*, double x) { v.push_back(x); }, b, in, k, rho, delta, m);
  return v;
}

const std::vector<ColumnInfo>& uub_columns() {
  static const std::vector<ColumnInfo> cols = [] {
    std::vector<ColumnInfo> c;
    emit_uub([&](const char* name, const char* unit, const char* desc, double) { c.push_back({name, unit, desc}); },
             uub::Bound{}, uub::Inputs{}, 0, 0, 0, uub::Measured{});
    return c;
  }();
  return cols;
}

}  // namespace slung
