// Compiled with -fno-exceptions -fno-rtti: the umbrella header must build as firmware would.
// firmware.hpp comes first and alone: it must pull no Eigen (the baselines' matrix functions
// live in baseline/).
#include <ehvalve/firmware.hpp>

#if defined(EIGEN_CORE_H) || defined(EIGEN_MATRIX_FUNCTIONS)
#error "<ehvalve/firmware.hpp> must not include Eigen"
#endif

#include <ehvalve/ehvalve.hpp>

#if defined(__cpp_exceptions) || defined(__GXX_RTTI)
#error "this translation unit must be compiled with -fno-exceptions -fno-rtti"
#endif

// Instantiate the firmware blocks in float so that their bodies are compiled too.
template class ehvalve::EmcPredictor<float, 4>;
// DigitalController<float>'s composition, and the other dead-band policies.
template class ehvalve::PositionController<float, 4, ehvalve::DitherCompensation<float>,
                                           ehvalve::FrictionCompensation<float>,
                                           ehvalve::FlowForceCompensation<float>>;
template class ehvalve::Pidd2Law<float, ehvalve::PlayInverse<float>>;
template class ehvalve::Pidd2Law<float, ehvalve::SteepProportionalGain<float>>;
template class ehvalve::Pidd2Law<float>;
template class ehvalve::TustinPidd2<float>;
template class ehvalve::Supervisor<float>;
template class ehvalve::InnovationMonitor<float>;
