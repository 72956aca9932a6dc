// Fixed-capacity Eigen types for the design maths: sized at run time up to design_capacity, stored
// inline (no heap), so that one instantiation per scalar of each solver (eigenvalues, LU) serves
// every caller and every predictor order: per-size fixed types cost minutes of compile time.
#pragma once
#include <complex>
#include <concepts>
#include <utility>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <ehvalve/status.hpp>

namespace ehvalve {

// The largest state dimension a design matrix may have. The largest in use: the digital closed
// loop, 14 sampled-valve states (8 ticks of delay) + 8 predictor states + 1 integral = 23.
inline constexpr int design_capacity = 32;

template <class S>
using DesignMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor,
                                   design_capacity, design_capacity>;
template <class S>
using DesignVector = Eigen::Matrix<S, Eigen::Dynamic, 1, Eigen::ColMajor, design_capacity, 1>;
template <class S>
using DesignRow = Eigen::Matrix<S, 1, Eigen::Dynamic, Eigen::RowMajor, 1, design_capacity>;

// Rejects at compile time a matrix whose size is known and too large for DesignMatrix.
template <class Derived>
inline constexpr bool fits_design_capacity =
    Derived::MaxRowsAtCompileTime !=
    Eigen::Dynamic&& Derived::MaxRowsAtCompileTime <=
        design_capacity&& Derived::MaxColsAtCompileTime !=
    Eigen::Dynamic&& Derived::MaxColsAtCompileTime <= design_capacity;

// The eigenvalues of a square matrix, in Eigen's order, and the verdict: out_of_range ("matrix")
// when it is not square, not_finite when the real Schur iteration fails (a NaN or an infinity).
template <std::floating_point S>
struct Eigenvalues {
  DesignVector<std::complex<S>> values;
  Validation validation{};
};

// The one solver of the design maths (real Schur form, no eigenvectors); no heap.
template <std::floating_point S>
[[nodiscard]] Eigenvalues<S> eigenvalues(const DesignMatrix<S>& a) noexcept {
  Eigenvalues<S> out;
  if (a.rows() != a.cols()) {
    out.validation = reject(Status::out_of_range, "matrix");
    return out;
  }
  const Eigen::EigenSolver<DesignMatrix<S>> solver(a, false);
  out.values = solver.eigenvalues();
  if (solver.info() != Eigen::Success) out.validation = reject(Status::not_finite, "matrix");
  return out;
}

// Any real matrix expression whose size is bounded at compile time by design_capacity.
template <class Derived>
requires std::floating_point<typename Derived::Scalar>
[[nodiscard]] Eigenvalues<typename Derived::Scalar> eigenvalues(
    const Eigen::MatrixBase<Derived>& a) noexcept {
  static_assert(fits_design_capacity<Derived>,
                "a design matrix holds at most design_capacity rows and columns");
  return eigenvalues(DesignMatrix<typename Derived::Scalar>(a));
}

// x with (z·I - A)·x = b for a real A, by Gaussian elimination with partial pivoting written out
// (Eigen's blocked LU would link a heap path into a target that designs at start-up): the
// resolvent of every frequency response (a caller near z = 1 passes A - I and z - 1 to keep the
// digits). A singular z·I - A gives non-finite entries.
template <std::floating_point S>
[[nodiscard]] DesignVector<std::complex<S>> solve_resolvent(
    const DesignMatrix<S>& a, std::complex<S> z, const DesignVector<std::complex<S>>& b) noexcept {
  using C = std::complex<S>;
  const Eigen::Index n = a.rows();
  DesignMatrix<C> m = -a.template cast<C>();
  m.diagonal().array() += z;
  DesignVector<C> x = b;
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Index pivot = k;
    for (Eigen::Index i = k + 1; i < n; ++i)
      if (std::norm(m(i, k)) > std::norm(m(pivot, k))) pivot = i;
    if (pivot != k) {
      m.row(k).swap(m.row(pivot));
      std::swap(x(k), x(pivot));
    }
    for (Eigen::Index i = k + 1; i < n; ++i) {
      const C f = m(i, k) / m(k, k);
      for (Eigen::Index j = k + 1; j < n; ++j) m(i, j) -= f * m(k, j);
      x(i) -= f * x(k);
    }
  }
  for (Eigen::Index k = n - 1; k >= 0; --k) {
    C sum = x(k);
    for (Eigen::Index j = k + 1; j < n; ++j) sum -= m(k, j) * x(j);
    x(k) = sum / m(k, k);
  }
  return x;
}

}  // namespace ehvalve
