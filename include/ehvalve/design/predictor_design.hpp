// Design maths of the EMC state predictor (docs/MODEL.md §4.2, eqs. 18-30): the entry point,
// which includes its parts:
//   design/predictor_matching.hpp  gains from complementary eigenvalues by polynomial matching
//                                  (eqs. 18-21), constexpr and free of Eigen, for compile-time
//                                  designs; the paper's Table 2 design;
//   design/predictor_response.hpp  the transfer functions of eq. 23, from the coefficients and
//                                  from the state space;
//   design/predictor_checks.hpp    the eq. 24 checks, the discrete Bode integral of eq. 25 and the
//                                  bounds it implies.
#pragma once
#include <ehvalve/design/predictor_checks.hpp>
#include <ehvalve/design/predictor_matching.hpp>
#include <ehvalve/design/predictor_response.hpp>
