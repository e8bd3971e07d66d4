// The rollout's inner loop in C++ on Pinocchio: the compiled path of dcji_pin.rollout.
//
// One Kernel holds a pinocchio::Model rebuilt from the Python model's arrays (joints, their
// placements, axes and inertias: dcji_pin.kernel hands them over) and the rows N = [A; S] of a
// System as a fixed combination of frame-Jacobian components (constraints.VelocityRows), with
// the bilinear tables of tape.StageTape for d(N v)/dq. Kernel.run is one RK4 rollout:
//
//   stage (q, u):  computeJointJacobians, the frames' Jacobians J_f (6, nv) from data.J on their
//                  support columns, NS = comb J + const, N = [W A_raw; S] (W = U_l^T, the
//                  leading left singular vectors, by Jacobi rotations when the rows are redundant),
//                  LU of N: v = N^-1 [0; u], N^-1, the 1-norm condition check,
//                  d(Gu)/dq = -N^-1 W d(N v)/dq (the cross and turn products of StageTape) over
//                  the rows of d(N v)/dq that can be nonzero,
//   step:          c_{n+1} = c_n + h/6 (k1 + 2 k2 + 2 k3 + k4), the discrete variational
//                  equation d_i = D_i (Xi + a_i h d_{i-1}) + G_i P(t_i), Xi_{n+1} = Xi_n + h/6 (...).
//
// Kernel.metric forms R = sum_n w_n F_n (x) f_n f_n^T, F = G^T M G, with M by CRBA (or given).
// Every failure (a singular or ill-conditioned N, a change of rank, a diverging motion) is a
// status code: the Python reference path then runs the same rollout and raises its error.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SVD>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

namespace nb = nanobind;
namespace pin = pinocchio;

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using MapR = Eigen::Map<RowMat>;
using CMapR = Eigen::Map<const RowMat>;
using Vec = Eigen::VectorXd;
using MapV = Eigen::Map<Vec>;
using CMapV = Eigen::Map<const Vec>;
using In = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<double, nb::c_contig, nb::device::cpu>;

// The joints the kernel builds: the abelian ones of dcji_pin.model (one dof; a continuous joint
// has nq = 2). A collection of 12 types, not Pinocchio's 25, keeps the variant's visitors (and
// the compilation) small.
template<typename _Scalar, int _Options>
struct AbelianJointsTpl {
  typedef _Scalar Scalar;
  static constexpr int Options = _Options;
  typedef pin::JointModelRevoluteTpl<Scalar, Options, 0> JointModelRX;
  typedef pin::JointModelRevoluteTpl<Scalar, Options, 1> JointModelRY;
  typedef pin::JointModelRevoluteTpl<Scalar, Options, 2> JointModelRZ;
  typedef pin::JointModelRevoluteUnalignedTpl<Scalar, Options> JointModelRevoluteUnaligned;
  typedef pin::JointModelRevoluteUnboundedTpl<Scalar, Options, 0> JointModelRUBX;
  typedef pin::JointModelRevoluteUnboundedTpl<Scalar, Options, 1> JointModelRUBY;
  typedef pin::JointModelRevoluteUnboundedTpl<Scalar, Options, 2> JointModelRUBZ;
  typedef pin::JointModelRevoluteUnboundedUnalignedTpl<Scalar, Options>
    JointModelRevoluteUnboundedUnaligned;
  typedef pin::JointModelPrismaticTpl<Scalar, Options, 0> JointModelPX;
  typedef pin::JointModelPrismaticTpl<Scalar, Options, 1> JointModelPY;
  typedef pin::JointModelPrismaticTpl<Scalar, Options, 2> JointModelPZ;
  typedef pin::JointModelPrismaticUnalignedTpl<Scalar, Options> JointModelPrismaticUnaligned;
  // Pinocchio's Model and Data look for mimic joints in every collection
  typedef pin::JointModelMimicTpl<Scalar, Options, AbelianJointsTpl> JointModelMimic;
  typedef pin::JointDataMimicTpl<Scalar, Options, AbelianJointsTpl> JointDataMimic;
  typedef boost::variant<JointModelRX, JointModelRY, JointModelRZ, JointModelRevoluteUnaligned,
                         JointModelRUBX, JointModelRUBY, JointModelRUBZ,
                         JointModelRevoluteUnboundedUnaligned, JointModelPX, JointModelPY,
                         JointModelPZ, JointModelPrismaticUnaligned,
                         boost::recursive_wrapper<JointModelMimic>>
    JointModelVariant;
  typedef boost::variant<
    pin::JointDataRevoluteTpl<Scalar, Options, 0>, pin::JointDataRevoluteTpl<Scalar, Options, 1>,
    pin::JointDataRevoluteTpl<Scalar, Options, 2>,
    pin::JointDataRevoluteUnalignedTpl<Scalar, Options>,
    pin::JointDataRevoluteUnboundedTpl<Scalar, Options, 0>,
    pin::JointDataRevoluteUnboundedTpl<Scalar, Options, 1>,
    pin::JointDataRevoluteUnboundedTpl<Scalar, Options, 2>,
    pin::JointDataRevoluteUnboundedUnalignedTpl<Scalar, Options>,
    pin::JointDataPrismaticTpl<Scalar, Options, 0>, pin::JointDataPrismaticTpl<Scalar, Options, 1>,
    pin::JointDataPrismaticTpl<Scalar, Options, 2>,
    pin::JointDataPrismaticUnalignedTpl<Scalar, Options>, boost::recursive_wrapper<JointDataMimic>>
    JointDataVariant;
};
using Joints = AbelianJointsTpl<double, 0>;
using Model = pin::ModelTpl<double, 0, AbelianJointsTpl>;
using Data = pin::DataTpl<double, 0, AbelianJointsTpl>;
using JointModel = pin::JointModelTpl<double, 0, AbelianJointsTpl>;
using Inertia = pin::InertiaTpl<double, 0>;
using SE3 = pin::SE3Tpl<double, 0>;

// sparse rows: out.row(r) += coef * x.row(a) (.* y.row(b))
struct Term {
  int r, a, b;
  double coef;
};

enum Status { OK = 0, DIVERGED = 1, SINGULAR = 2, ILL_CONDITIONED = 3, RANK_CHANGED = 4 };

static SE3 se3_of(const double *T) {  // a 4 x 4 row-major homogeneous matrix
  Eigen::Matrix3d R;
  Eigen::Vector3d p;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = T[4 * i + j];
    p(i) = T[4 * i + 3];
  }
  return SE3(R, p);
}

static JointModel joint_of(const std::string &kind, const Eigen::Vector3d &axis) {
  if (kind == "JointModelRX") return Joints::JointModelRX();
  if (kind == "JointModelRY") return Joints::JointModelRY();
  if (kind == "JointModelRZ") return Joints::JointModelRZ();
  if (kind == "JointModelPX") return Joints::JointModelPX();
  if (kind == "JointModelPY") return Joints::JointModelPY();
  if (kind == "JointModelPZ") return Joints::JointModelPZ();
  if (kind == "JointModelRUBX") return Joints::JointModelRUBX();
  if (kind == "JointModelRUBY") return Joints::JointModelRUBY();
  if (kind == "JointModelRUBZ") return Joints::JointModelRUBZ();
  if (kind == "JointModelRevoluteUnaligned") return Joints::JointModelRevoluteUnaligned(axis);
  if (kind == "JointModelPrismaticUnaligned") return Joints::JointModelPrismaticUnaligned(axis);
  if (kind == "JointModelRevoluteUnboundedUnaligned")
    return Joints::JointModelRevoluteUnboundedUnaligned(axis);
  throw std::invalid_argument("the compiled kernel has no joint of type " + kind);
}

// The small dense algebra of a stage on row-major arrays (leading dimension = the row's length
// unless given): plain loops, whose inner loop runs along a row, so that the compiler
// vectorises it; Eigen's dynamic-size products cost more in dispatch than in arithmetic at
// these sizes (nv <= ~20).

// C (r, c) = alpha A (r, p) B (p, c), or C += alpha A B with accumulate. CT > 0: c = CT known
// at compile time (the inner loop unrolled; the same operations in the same order).
template<int CT>
static inline void mm_t(int r, int p, int c_, const double *A, int lda, const double *B, int ldb,
                        double *C, int ldc, double alpha, bool accumulate) {
  const int c = CT > 0 ? CT : c_;
  for (int i = 0; i < r; ++i) {
    double *Ci = C + size_t(i) * ldc;
    if (!accumulate)
      for (int j = 0; j < c; ++j) Ci[j] = 0.0;
    const double *Ai = A + size_t(i) * lda;
    for (int k = 0; k < p; ++k) {
      const double a = alpha * Ai[k];
      const double *Bk = B + size_t(k) * ldb;
      for (int j = 0; j < c; ++j) Ci[j] += a * Bk[j];
    }
  }
}

template<int... Cs>
static inline void mm_dispatch(std::integer_sequence<int, Cs...>, int r, int p, int c,
                               const double *A, int lda, const double *B, int ldb, double *C,
                               int ldc, double alpha, bool accumulate) {
  using F = void (*)(int, int, int, const double *, int, const double *, int, double *, int,
                     double, bool);
  static constexpr F table[] = {&mm_t<Cs>...};  // table[c] = mm_t<c> (mm_t<0>: any c)
  const F f = c < int(sizeof...(Cs)) ? table[c] : &mm_t<0>;
  f(r, p, c, A, lda, B, ldb, C, ldc, alpha, accumulate);
}

static inline void mm(int r, int p, int c, const double *A, int lda, const double *B, int ldb,
                      double *C, int ldc, double alpha, bool accumulate) {
  mm_dispatch(std::make_integer_sequence<int, 33>(), r, p, c, A, lda, B, ldb, C, ldc, alpha,
              accumulate);
}

static inline double norm1(int n, const double *A, int lda) {  // max column sum of (n, n)
  double best = 0.0;
  for (int j = 0; j < n; ++j) {
    double sum = 0.0;
    for (int i = 0; i < n; ++i) sum += std::abs(A[size_t(i) * lda + j]);
    if (!(sum <= best)) best = sum;  // (a NaN sum wins, as in Eigen's maxCoeff of NaNs)
  }
  return best;
}

// The SVD of a short wide A (r, n) by one-sided (Hestenes) Jacobi rotations of its rows:
// Y = V A with V (r, r) orthogonal and the rows of Y orthogonal, so A = V^T Y, the left singular
// vectors are the rows of V and the singular values the rows' norms (both returned sorted,
// largest first: sigma (r), U (r, r) row i = the i-th vector). The rotations are applied
// until every pair is orthogonal to rounding; false when that takes more than 60 sweeps. With
// warm, the rotations start from V = U (the last call's vectors, which the stages of a rollout
// nearly share), else from V = I.
static bool row_jacobi_svd(int r, int n, const double *A, double *Y, double *V, double *U,
                           double *sigma, double *norms, bool warm) {
  if (warm) {
    std::copy(U, U + size_t(r) * r, V);
    mm(r, r, n, V, r, A, n, Y, n, 1.0, false);
  } else {
    std::copy(A, A + size_t(r) * n, Y);
    std::fill(V, V + size_t(r) * r, 0.0);
    for (int i = 0; i < r; ++i) V[size_t(i) * r + i] = 1.0;
  }
  const double eps = std::numeric_limits<double>::epsilon();
  double total = 0.0;
  for (int i = 0; i < r * n; ++i) total += A[i] * A[i];
  const double floor = eps * eps * total;  // |y_i . y_j| below it: orthogonal to rounding
  for (int i = 0; i < r; ++i) {
    double sq = 0.0;
    for (int j = 0; j < n; ++j) sq += Y[size_t(i) * n + j] * Y[size_t(i) * n + j];
    norms[i] = sq;
  }
  bool rotated = true;
  for (int sweep = 0; rotated; ++sweep) {
    if (sweep == 60) return false;
    rotated = false;
    for (int p = 0; p < r - 1; ++p)
      for (int q = p + 1; q < r; ++q) {
        double *yp = Y + size_t(p) * n, *yq = Y + size_t(q) * n;
        double g = 0.0;
        for (int j = 0; j < n; ++j) g += yp[j] * yq[j];
        const double alpha = norms[p], beta = norms[q];
        if (std::abs(g) <= std::max(eps * std::sqrt(alpha * beta), floor)) continue;
        rotated = true;
        const double zeta = (beta - alpha) / (2.0 * g);
        const double t =
          (zeta >= 0.0 ? 1.0 : -1.0) / (std::abs(zeta) + std::sqrt(1.0 + zeta * zeta));
        const double c = 1.0 / std::sqrt(1.0 + t * t), sn = c * t;
        double np_ = 0.0, nq_ = 0.0;
        for (int j = 0; j < n; ++j) {
          const double a = yp[j], b = yq[j];
          yp[j] = c * a - sn * b;
          yq[j] = sn * a + c * b;
          np_ += yp[j] * yp[j];
          nq_ += yq[j] * yq[j];
        }
        norms[p] = np_;
        norms[q] = nq_;
        double *vp = V + size_t(p) * r, *vq = V + size_t(q) * r;
        for (int j = 0; j < r; ++j) {
          const double a = vp[j], b = vq[j];
          vp[j] = c * a - sn * b;
          vq[j] = sn * a + c * b;
        }
      }
  }
  int order[64];
  for (int i = 0; i < r; ++i) order[i] = i;
  std::sort(order, order + r, [&](int a, int b) { return norms[a] > norms[b]; });
  for (int i = 0; i < r; ++i) {
    sigma[i] = std::sqrt(norms[order[i]]);
    std::copy(V + size_t(order[i]) * r, V + size_t(order[i] + 1) * r, U + size_t(i) * r);
  }
  return true;
}

// X = N^-1 [b, I] (n, n + 1) by Gaussian elimination with partial pivoting (LAPACK's dgesv
// algorithm, unblocked): false when a pivot is exactly zero. LU (n, n) is the work space.
// NT > 0: n = NT known at compile time (the same operations in the same order).
template<int NT>
static bool solve_inverse_t(int n_, const double *N, const double *b, double *LU, double *X) {
  const int n = NT > 0 ? NT : n_;
  const int w = n + 1;
  std::copy(N, N + size_t(n) * n, LU);
  for (int i = 0; i < n; ++i) {
    double *Xi = X + size_t(i) * w;
    Xi[0] = b[i];
    for (int j = 0; j < n; ++j) Xi[1 + j] = (i == j) ? 1.0 : 0.0;
  }
  for (int k = 0; k < n; ++k) {
    int p = k;
    double best = std::abs(LU[size_t(k) * n + k]);
    for (int i = k + 1; i < n; ++i)
      if (std::abs(LU[size_t(i) * n + k]) > best) best = std::abs(LU[size_t(p = i) * n + k]);
    if (best == 0.0) return false;
    if (p != k) {
      std::swap_ranges(LU + size_t(k) * n, LU + size_t(k + 1) * n, LU + size_t(p) * n);
      std::swap_ranges(X + size_t(k) * w, X + size_t(k + 1) * w, X + size_t(p) * w);
    }
    const double *Lk = LU + size_t(k) * n, *Xk = X + size_t(k) * w;
    const double inv = 1.0 / Lk[k];
    for (int i = k + 1; i < n; ++i) {
      double *Li = LU + size_t(i) * n;
      const double f = Li[k] * inv;
      Li[k] = f;
      if (f != 0.0) {
        for (int j = k + 1; j < n; ++j) Li[j] -= f * Lk[j];
        double *Xi = X + size_t(i) * w;
        for (int j = 0; j < w; ++j) Xi[j] -= f * Xk[j];
      }
    }
  }
  for (int k = n - 1; k >= 0; --k) {  // back substitution, all right-hand sides at once
    const double *Lk = LU + size_t(k) * n;
    double *Xk = X + size_t(k) * w;
    for (int i = k + 1; i < n; ++i) {
      const double f = Lk[i];
      const double *Xi = X + size_t(i) * w;
      for (int j = 0; j < w; ++j) Xk[j] -= f * Xi[j];
    }
    const double d = Lk[k];
    for (int j = 0; j < w; ++j) Xk[j] /= d;
  }
  return true;
}

template<int... Ns>
static bool solve_dispatch(std::integer_sequence<int, Ns...>, int n, const double *N,
                           const double *b, double *LU, double *X) {
  using F = bool (*)(int, const double *, const double *, double *, double *);
  static constexpr F table[] = {&solve_inverse_t<Ns>...};
  const F f = n < int(sizeof...(Ns)) ? table[n] : &solve_inverse_t<0>;
  return f(n, N, b, LU, X);
}

static bool solve_inverse(int n, const double *N, const double *b, double *LU, double *X) {
  return solve_dispatch(std::make_integer_sequence<int, 17>(), n, N, b, LU, X);
}

struct Kernel {
  Model model;
  Data data;
  int nq, nv, m, l, l_raw, n_rows, n_keys;
  std::vector<pin::JointIndex> key_joint;
  std::vector<SE3> key_place;
  std::vector<Term> comb_terms, cross_terms, turn_terms;
  std::vector<pin::ReferenceFrame> key_ref;
  RowMat comb, cnst, Qc, Qt, support;
  std::vector<int> ca, cb, ta, tb, cross_rows;
  std::vector<Term> support_terms;  // (k, i) of support's nonzeros: M_v[i, k] = support[i, k] v_i
  std::vector<int> live;  // the rows of d(N v)/dq that can be nonzero (the others never are)
  bool factored;          // D = -(N^-1)[:, live] dN[live] and D Xi likewise: 2 |live| < nv
  bool has_const, redundant, identity_q;
  Vec q_neutral;
  double rank_rtol, cond_max;
  // work space: row-major, the leading dimension is the row's length (X: nv + 1)
  std::vector<std::vector<int>> key_cols;  // the velocity columns each frame moves with
  RowMat Js, NS, JM, dNS, dN, Nm, LU, X, Ul, Xi, Xt, d[4], Pn, Pd, Tt;
  std::vector<double> PnS[4], PdS[4];  // the factors of the step's four D
  Vec nu, tmp;
  Eigen::JacobiSVD<Eigen::MatrixXd> svd;  // A_raw = U S V^T when the row rotations fail
  RowMat Y, Vr, Ur;  // the row rotations' work space: Y = V A_raw, U sorted
  Vec sig, norms;
  bool warm = false;  // Ur holds the last stage's vectors (reset by every run, stages, velocity)
  Vec rhs, v, q, c, cs, k[4];
  const double *Dp[4], *Gp[4];

  // joints: kind, parent, placement (4 x 4), axis (3), inertia (mass, lever (3), I (3 x 3));
  // keys: joint, placement (4 x 4), reference (0 LOCAL, 1 LOCAL_WORLD_ALIGNED) of each frame
  Kernel(std::vector<std::string> kinds, std::vector<int> parents, In placements, In axes,
         In mass, In lever, In rot_inertia, In armature, In q_neutral_, bool identity_q_,
         std::vector<int> key_joints, In key_placements, std::vector<int> key_refs, In comb_,
         In cnst_, int l_, bool redundant_, std::vector<int> ca_, std::vector<int> cb_, In Qc_,
         std::vector<int> ta_, std::vector<int> tb_, In Qt_, In support_, double rank_rtol_,
         double cond_max_) {
    const size_t nj = kinds.size();
    for (size_t j = 0; j < nj; ++j) {
      Eigen::Vector3d axis(axes.data()[3 * j], axes.data()[3 * j + 1], axes.data()[3 * j + 2]);
      pin::JointIndex id = model.addJoint(pin::JointIndex(parents[j]), joint_of(kinds[j], axis),
                                          se3_of(placements.data() + 16 * j),
                                          "joint_" + std::to_string(j + 1));
      Eigen::Vector3d c_(lever.data()[3 * j], lever.data()[3 * j + 1], lever.data()[3 * j + 2]);
      Eigen::Matrix3d I;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) I(a, b) = rot_inertia.data()[9 * j + 3 * a + b];
      model.inertias[id] = Inertia(mass.data()[j], c_, I);
    }
    nq = model.nq;
    nv = model.nv;
    if (int(armature.shape(0)) != nv || int(q_neutral_.shape(0)) != nq)
      throw std::invalid_argument("the model's sizes differ from the arrays handed over");
    model.armature = CMapV(armature.data(), nv);
    data = Data(model);
    q_neutral = CMapV(q_neutral_.data(), nq);
    identity_q = identity_q_;
    n_keys = int(key_joints.size());
    for (int i = 0; i < n_keys; ++i) {
      key_joint.push_back(pin::JointIndex(key_joints[i]));
      key_place.push_back(se3_of(key_placements.data() + 16 * i));
      key_ref.push_back(key_refs[i] == 0 ? pin::LOCAL : pin::LOCAL_WORLD_ALIGNED);
    }
    n_rows = int(comb_.shape(0));
    comb = CMapR(comb_.data(), n_rows, 6 * n_keys);
    cnst = CMapR(cnst_.data(), n_rows, nv);
    has_const = cnst.cwiseAbs().maxCoeff() > 0.0;
    l = l_;
    m = nv - l;
    l_raw = n_rows - m;
    redundant = redundant_;
    ca = ca_;
    cb = cb_;
    ta = ta_;
    tb = tb_;
    Qc = CMapR(Qc_.data(), n_rows, int(ca.size()));
    Qt = CMapR(Qt_.data(), n_rows, int(ta.size()));
    support = CMapR(support_.data(), nv, nv);
    rank_rtol = rank_rtol_;
    cond_max = cond_max_;
    Js = RowMat::Zero(6 * n_keys, nv);
    NS = RowMat::Zero(n_rows, nv);
    JM = RowMat::Zero(6 * n_keys, nv);
    for (int a : ca)  // the rows of J M_v the cross products use
      if (std::find(cross_rows.begin(), cross_rows.end(), a) == cross_rows.end())
        cross_rows.push_back(a);
    nu = Vec::Zero(Qt.cols());
    for (int i = 0; i < nv; ++i)
      for (int kk = 0; kk < nv; ++kk)
        if (support(i, kk) != 0.0) support_terms.push_back({kk, i, 0, support(i, kk)});
    for (int r = 0; r < n_rows; ++r) {
      for (int p = 0; p < comb.cols(); ++p)
        if (comb(r, p) != 0.0) comb_terms.push_back({r, p, 0, comb(r, p)});
      for (int p = 0; p < Qc.cols(); ++p)
        if (Qc(r, p) != 0.0) cross_terms.push_back({r, ca[p], cb[p], Qc(r, p)});
      for (int p = 0; p < Qt.cols(); ++p)
        if (Qt(r, p) != 0.0) turn_terms.push_back({r, p, tb[p], Qt(r, p)});
    }
    dNS = RowMat::Zero(n_rows, nv);
    dN = RowMat::Zero(nv, nv);
    {
      std::vector<bool> active(n_rows, false);
      for (const Term &t : cross_terms) active[t.r] = true;
      for (const Term &t : turn_terms) active[t.r] = true;
      const bool raw_active = std::find(active.begin(), active.begin() + l_raw, true) !=
                              active.begin() + l_raw;
      for (int r = 0; r < nv; ++r) {
        const bool on = redundant ? (r < l ? raw_active : bool(active[l_raw + r - l]))
                                  : bool(active[r]);
        if (on) live.push_back(r);
      }
    }
    factored = 2 * int(live.size()) < nv;
    Pn = RowMat::Zero(nv, std::max<int>(live.size(), 1));
    Pd = RowMat::Zero(std::max<int>(live.size(), 1), nv);
    Nm = RowMat::Zero(nv, nv);
    LU = RowMat::Zero(nv, nv);
    X = RowMat::Zero(nv, nv + 1);
    Ul = RowMat::Zero(std::max(l, 1), std::max(l_raw, 1));
    tmp = Vec::Zero(nv);
    for (int i = 0; i < n_keys; ++i) {  // the columns of the joints that support frame i
      std::vector<int> cols;
      for (pin::JointIndex j : model.supports[key_joint[i]])
        for (int cc = 0; cc < model.nvs[j]; ++cc) cols.push_back(model.idx_vs[j] + cc);
      key_cols.push_back(cols);
    }
    if (redundant) {
      svd = Eigen::JacobiSVD<Eigen::MatrixXd>(l_raw, nv, Eigen::ComputeThinU);
      Y = RowMat::Zero(l_raw, nv);
      Vr = RowMat::Zero(l_raw, l_raw);
      Ur = RowMat::Zero(l_raw, l_raw);
      sig = Vec::Zero(l_raw);
      norms = Vec::Zero(l_raw);
    }
    rhs = Vec::Zero(nv);
    v = Vec::Zero(nv);
    q = Vec::Zero(nq);
    c = Vec::Zero(nv);
    cs = Vec::Zero(nv);
    for (auto &ki : k) ki = Vec::Zero(nv);
  }

  void q_of(const Vec &cc, Vec &out) {
    if (identity_q)
      out = cc;
    else
      pin::integrate(model, q_neutral, cc, out);
  }

  // The frames' Jacobians Js (6 n_keys, nv) from the joints' (data.J, at the world's origin):
  // the frame's origin p moves with v + w x p; LOCAL turns (v + w x p, w) by R^T.
  void frame_jacobians() {
    for (int i = 0; i < n_keys; ++i) {
      const SE3 oMf = data.oMi[key_joint[i]] * key_place[i];
      const Eigen::Matrix3d &R = oMf.rotation();
      const Eigen::Vector3d &p = oMf.translation();
      const bool local = key_ref[i] == pin::LOCAL;
      double *J0 = Js.data() + size_t(6 * i) * nv;
      for (int cc : key_cols[i]) {
        const auto col = data.J.col(cc);
        const Eigen::Vector3d w = col.tail<3>();
        const Eigen::Vector3d lin = col.head<3>() + w.cross(p);
        if (local) {
          const Eigen::Vector3d a = R.transpose() * lin, b = R.transpose() * w;
          for (int r = 0; r < 3; ++r) {
            J0[size_t(r) * nv + cc] = a(r);
            J0[size_t(r + 3) * nv + cc] = b(r);
          }
        } else {
          for (int r = 0; r < 3; ++r) {
            J0[size_t(r) * nv + cc] = lin(r);
            J0[size_t(r + 3) * nv + cc] = w(r);
          }
        }
      }
    }
  }

  // The reduction of redundant rows: Ul (l, l_raw) = the leading left singular vectors of
  // A_raw = NS[:l_raw] (l_raw, nv), by rotations of its rows (Eigen's SVD if they fail to
  // converge); false when the rank is not l (sigma_i counts when > rank_rtol max(sigma_1, 1)).
  bool reduce_rows() {
    const double *A = NS.data();
    if (l == 0) return false;
    if (l_raw <= 64 &&
        row_jacobi_svd(l_raw, nv, A, Y.data(), Vr.data(), Ur.data(), sig.data(), norms.data(),
                       warm)) {
      warm = true;
      const double tol = rank_rtol * std::max(sig(0), 1.0);
      if (!(sig(l - 1) > tol) || (l < l_raw && sig(l) > tol)) return false;
      Ul = Ur.topRows(l);
      return true;
    }
    warm = false;
    svd.compute(CMapR(A, l_raw, nv), Eigen::ComputeThinU);
    const Vec &sigma = svd.singularValues();
    const double tol = rank_rtol * std::max(sigma(0), 1.0);
    if (!(sigma(l - 1) > tol) || (l < sigma.size() && sigma(l) > tol)) return false;
    Ul = svd.matrixU().leftCols(l).transpose();
    return true;
  }

  // One stage at q (nq), u (m): v, N, X = N^-1 [0; u | I] and, with derivatives, d(N v)/dq.
  int stage(const Vec &qq, const double *u, bool derivatives) {
    pin::computeJointJacobians(model, data, qq);
    frame_jacobians();
    double *ns = NS.data();
    const double *js = Js.data();
    if (has_const)
      std::copy(cnst.data(), cnst.data() + size_t(n_rows) * nv, ns);
    else
      std::fill(ns, ns + size_t(n_rows) * nv, 0.0);
    for (const Term &t : comb_terms) {
      double *o = ns + size_t(t.r) * nv;
      const double *x = js + size_t(t.a) * nv;
      for (int j = 0; j < nv; ++j) o[j] += t.coef * x[j];
    }
    if (!NS.allFinite()) return DIVERGED;
    double *nm = Nm.data();
    if (redundant) {
      if (!reduce_rows()) return RANK_CHANGED;
      mm(l, l_raw, nv, Ul.data(), l_raw, ns, nv, nm, nv, 1.0, false);
      std::copy(ns + size_t(l_raw) * nv, ns + size_t(n_rows) * nv, nm + size_t(l) * nv);
    } else {
      std::copy(ns, ns + size_t(nv) * nv, nm);
    }
    rhs.head(l).setZero();
    rhs.tail(m) = CMapV(u, m);
    if (!solve_inverse(nv, nm, rhs.data(), LU.data(), X.data())) return SINGULAR;
    const double *x = X.data();
    for (int i = 0; i < nv; ++i) v(i) = x[size_t(i) * (nv + 1)];
    const double cond = norm1(nv, nm, nv) * norm1(nv, x + 1, nv + 1);
    if (!(cond <= cond_max)) return std::isfinite(cond) ? ILL_CONDITIONED : DIVERGED;
    if (derivatives) {
      // d(J_f v)/dq_k = (J_f M_v)_k x_m (J_f)_k, M_v[i, k] = support[i, k] v_i
      double *jm = JM.data(), *dns = dNS.data();
      for (int a : cross_rows) {
        const double *ja = js + size_t(a) * nv;
        double *o = jm + size_t(a) * nv;
        std::fill(o, o + nv, 0.0);
        for (const Term &t : support_terms) o[t.r] += (ja[t.a] * v(t.a)) * t.coef;
      }
      std::fill(dns, dns + size_t(n_rows) * nv, 0.0);
      for (const Term &t : cross_terms) {
        double *o = dns + size_t(t.r) * nv;
        const double *pa = jm + size_t(t.a) * nv, *pb = js + size_t(t.b) * nv;
        for (int j = 0; j < nv; ++j) o[j] += t.coef * (pa[j] * pb[j]);
      }
      for (int p = 0; p < int(ta.size()); ++p) {
        const double *pa = js + size_t(ta[p]) * nv;
        double dot = 0.0;
        for (int j = 0; j < nv; ++j) dot += pa[j] * v(j);
        nu(p) = dot;
      }
      for (const Term &t : turn_terms) {
        double *o = dns + size_t(t.r) * nv;
        const double *pb = js + size_t(t.b) * nv;
        const double f = t.coef * nu(t.a);
        for (int j = 0; j < nv; ++j) o[j] += f * pb[j];
      }
      double *dn = dN.data();
      if (redundant) {
        mm(l, l_raw, nv, Ul.data(), l_raw, dns, nv, dn, nv, 1.0, false);
        std::copy(dns + size_t(l_raw) * nv, dns + size_t(n_rows) * nv, dn + size_t(l) * nv);
      } else {
        std::copy(dns, dns + size_t(nv) * nv, dn);
      }
    }
    return OK;
  }

  // G = N^-1 [0; I] (nv, m) of the last stage
  void write_G(double *g) const {
    const double *x = X.data();
    for (int r = 0; r < nv; ++r)
      for (int j = 0; j < m; ++j) g[size_t(r) * m + j] = x[size_t(r) * (nv + 1) + 1 + l + j];
  }

  // D = d(Gu)/dq = -N^-1 d(N v)/dq (nv, nv) of the last stage, as -Pn Pd with its factors
  // Pn = (N^-1)[:, live] (nv, |live|) and Pd = dN[live] (|live|, nv) kept in pn, pd
  void write_D(double *dr, double *pn, double *pd) const {
    const double *x = X.data();
    const int nz = int(live.size());
    for (int r = 0; r < nv; ++r)
      for (int j = 0; j < nz; ++j) pn[size_t(r) * nz + j] = x[size_t(r) * (nv + 1) + 1 + live[j]];
    for (int j = 0; j < nz; ++j)
      std::copy(dN.data() + size_t(live[j]) * nv, dN.data() + size_t(live[j] + 1) * nv,
                pd + size_t(j) * nv);
    mm(nv, nz, nv, pn, nz, pd, nv, dr, nv, -1.0, false);
  }

  // G (n, nv, m) and D = d(Gu)/dq (n, nv, nv) at the rows of Q (n, nq) and U (n, m): the
  // status of the first stage that fails (OK when none does).
  int stages(In Q, In U, Out G, Out D) {
    const size_t n = Q.shape(0);
    warm = false;
    for (size_t i = 0; i < n; ++i) {
      q = CMapV(Q.data() + i * nq, nq);
      int st = stage(q, U.data() + i * m, true);
      if (st != OK) return st;
      write_G(G.data() + i * nv * m);
      write_D(D.data() + i * nv * nv, Pn.data(), Pd.data());
    }
    return OK;
  }

  // One rollout. Records at stage i: Q[i] (nq), V[i] (nv), N[i] (nv, nv), G[i] (nv, m),
  // D[i] (nv, nv) with jacobian; C (N+1, nv) the nodes; Xi (N+1, nv, s) with sensitivities,
  // else (1, nv, s) the end; qT (nq), cT (nv); info = (speed_max, stages recorded).
  int run(In c0, In U_node, In U_mid, In f_stage, double h, int N, bool jacobian, bool last,
          bool sensitivities, Out Q, Out V, Out Nrec, Out G, Out Drec, Out C, Out XiOut,
          Out qT, Out cT, Out info) {
    const int k_ = int(f_stage.shape(2)), s = m * k_;
    const double hh = 0.5 * h, h6 = h / 6.0;
    const double *un = U_node.data(), *um = U_mid.data(), *fs = f_stage.data();
    c = CMapV(c0.data(), nv);
    warm = false;
    if (jacobian) {
      Xi = RowMat::Zero(nv, s);
      for (int i = 0; i < 4; ++i) {
        d[i].resize(nv, s);
        PnS[i].resize(size_t(nv) * live.size());
        PdS[i].resize(size_t(nv) * live.size());
      }
      Xt.resize(nv, s);
      Tt.resize(std::max<int>(live.size(), 1), s);
      if (sensitivities) MapR(XiOut.data(), nv, s).setZero();
    }
    double speed = 0.0;
    int n_rec = 0;
    static const double a[4] = {0.0, 0.5, 0.5, 1.0};
    auto record = [&](int i, int which, const double *u) -> int {
      int st = stage(q, u, jacobian);
      if (st != OK) return st;
      MapV(Q.data() + size_t(i) * nq, nq) = q;
      MapV(V.data() + size_t(i) * nv, nv) = v;
      std::copy(Nm.data(), Nm.data() + size_t(nv) * nv, Nrec.data() + size_t(i) * nv * nv);
      double *g = G.data() + size_t(i) * nv * m;
      write_G(g);
      if (jacobian) {
        double *dr = Drec.data() + size_t(i) * nv * nv;
        write_D(dr, which >= 0 && factored ? PnS[which].data() : Pn.data(),
                which >= 0 && factored ? PdS[which].data() : Pd.data());
        if (which >= 0) {
          Dp[which] = dr;
          Gp[which] = g;
        }
      }
      speed = std::max(speed, v.norm());
      n_rec = i + 1;
      return OK;
    };
    for (int n = 0; n < N; ++n) {
      MapR(C.data() + size_t(n) * nv, 1, nv) = c.transpose();
      const double *us[4] = {un + size_t(n) * m, um + size_t(n) * m, um + size_t(n) * m,
                             un + size_t(n + 1) * m};
      for (int i = 0; i < 4; ++i) {
        if (i == 0)
          cs = c;
        else
          cs = c + (i == 3 ? h : hh) * k[i - 1];
        q_of(cs, q);
        int st = record(4 * n + i, i, us[i]);
        if (st != OK) return st;
        k[i] = v;
      }
      c = c + h6 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3]);
      if (!c.allFinite()) return DIVERGED;
      if (jacobian) {  // d_i = D_i (Xi + a_i h d_{i-1}) + G_i P(t_i)
        for (int i = 0; i < 4; ++i) {
          const double *src = Xi.data();
          if (i > 0) {
            Xt = Xi + (a[i] * h) * d[i - 1];
            src = Xt.data();
          }
          double *di = d[i].data();
          if (factored) {  // D Xt = -Pn (Pd Xt)
            const int nz = int(live.size());
            mm(nz, nv, s, PdS[i].data(), nv, src, s, Tt.data(), s, 1.0, false);
            mm(nv, nz, s, PnS[i].data(), nz, Tt.data(), s, di, s, -1.0, false);
          } else {
            mm(nv, nv, s, Dp[i], nv, src, s, di, s, 1.0, false);
          }
          const double *f = fs + (size_t(n) * 4 + i) * k_;
          for (int r = 0; r < nv; ++r)
            for (int j = 0; j < m; ++j) {
              const double g = Gp[i][size_t(r) * m + j];
              double *o = di + size_t(r) * s + size_t(j) * k_;
              for (int kk = 0; kk < k_; ++kk) o[kk] += g * f[kk];
            }
        }
        Xi += h6 * (d[0] + 2.0 * d[1] + 2.0 * d[2] + d[3]);
        if (sensitivities) MapR(XiOut.data() + size_t(n + 1) * nv * s, nv, s) = Xi;
      }
    }
    MapR(C.data() + size_t(N) * nv, 1, nv) = c.transpose();
    q_of(c, q);
    MapV(qT.data(), nq) = q;
    MapV(cT.data(), nv) = c;
    if (last) {
      int st = record(4 * N, -1, un + size_t(N) * m);
      if (st != OK) return st;
    }
    if (jacobian && !sensitivities) MapR(XiOut.data(), nv, s) = Xi;
    info.data()[0] = speed;
    info.data()[1] = double(n_rec);
    return OK;
  }

  // M(q) by CRBA at every row of Q (n, nq), both triangles: (n, nv, nv).
  void inertia(In Q, Out M) {
    const size_t n = Q.shape(0);
    for (size_t i = 0; i < n; ++i) {
      pin::crba(model, data, CMapV(Q.data() + i * nq, nq));
      data.M.triangularView<Eigen::StrictlyLower>() =
          data.M.transpose().triangularView<Eigen::StrictlyLower>();
      MapR(M.data() + i * nv * nv, nv, nv) = data.M;
    }
  }

  // R = sum_n w_n F_n (x) f_n f_n^T (s, s), F_n = G_n^T M_n G_n, symmetrised; G (n, nv, m) at
  // the nodes, M (n, nv, nv), f (n, k), w (n).
  void metric(In G, In M, In f, In w, Out R) {
    // R[(p, a), (r, b)] = sum_n F_n[p, r] w_n f_n[a] f_n[b]: one product FT (m^2, n) WF (n, k^2)
    const int n = int(G.shape(0));
    const int k_ = int(f.shape(1)), s = m * k_;
    std::vector<double> FT(size_t(m) * m * n), WF(size_t(n) * k_ * k_),
      P(size_t(m) * m * k_ * k_);
    Eigen::MatrixXd F(m, m), MG(nv, m);
    for (int i = 0; i < n; ++i) {
      CMapR Gi(G.data() + size_t(i) * nv * m, nv, m);
      CMapR Mi(M.data() + size_t(i) * nv * nv, nv, nv);
      MG.noalias() = Mi.lazyProduct(Gi);
      F.noalias() = Gi.transpose().lazyProduct(MG);
      for (int p = 0; p < m; ++p)
        for (int r = 0; r < m; ++r) FT[size_t(p * m + r) * n + i] = F(p, r);
      const double *fi = f.data() + size_t(i) * k_;
      for (int a = 0; a < k_; ++a)
        for (int b = 0; b < k_; ++b)
          WF[size_t(i) * k_ * k_ + a * k_ + b] = (w.data()[i] * fi[a]) * fi[b];
    }
    mm(m * m, n, k_ * k_, FT.data(), n, WF.data(), k_ * k_, P.data(), k_ * k_, 1.0, false);
    MapR Rm(R.data(), s, s);
    for (int p = 0; p < m; ++p)
      for (int r = 0; r < m; ++r)
        for (int a = 0; a < k_; ++a)
          for (int b = 0; b < k_; ++b)
            Rm(p * k_ + a, r * k_ + b) = P[size_t(p * m + r) * k_ * k_ + a * k_ + b];
    RowMat sym = 0.5 * (Rm + Rm.transpose());
    Rm = sym;
  }

  // The smallest singular value of each of the n matrices N (n, nv, nv) into sigma (n), by the
  // rotations of their rows (Eigen's SVD when they do not converge).
  void sigma_min(In Nrec, Out sigma) {
    const size_t n = Nrec.shape(0);
    RowMat Yn(nv, nv), Vn(nv, nv), Un(nv, nv);
    Vec s(nv), sq(nv);
    for (size_t i = 0; i < n; ++i) {
      const double *Ni = Nrec.data() + i * nv * nv;
      if (row_jacobi_svd(nv, nv, Ni, Yn.data(), Vn.data(), Un.data(), s.data(), sq.data(),
                         false)) {
        sigma.data()[i] = s(nv - 1);
      } else {
        Eigen::JacobiSVD<Eigen::MatrixXd> full(CMapR(Ni, nv, nv));
        sigma.data()[i] = full.singularValues()(nv - 1);
      }
    }
  }

  // v = G(q(c)) u (nv) for the continuous integration: the status of the stage.
  int velocity(In c_, In u, Out out) {
    cs = CMapV(c_.data(), nv);
    q_of(cs, q);
    warm = false;
    int st = stage(q, u.data(), false);
    if (st == ILL_CONDITIONED) st = OK;  // as the Python velocity: only exact singularity
    if (st == OK) MapV(out.data(), nv) = v;
    return st;
  }
};

NB_MODULE(_dcji_pin_kernel, mod) {
  mod.doc() = "dcji-pin's compiled rollout on Pinocchio (see dcji_pin.kernel)";
  mod.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
  nb::class_<Kernel>(mod, "Kernel")
      .def(nb::init<std::vector<std::string>, std::vector<int>, In, In, In, In, In, In, In, bool,
                    std::vector<int>, In, std::vector<int>, In, In, int, bool, std::vector<int>,
                    std::vector<int>, In, std::vector<int>, std::vector<int>, In, In, double,
                    double>())
      .def_ro("nq", &Kernel::nq)
      .def_ro("nv", &Kernel::nv)
      .def("run", &Kernel::run)
      .def("inertia", &Kernel::inertia)
      .def("metric", &Kernel::metric)
      .def("velocity", &Kernel::velocity)
      .def("stages", &Kernel::stages)
      .def("sigma_min", &Kernel::sigma_min);
}
