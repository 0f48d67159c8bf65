// The extractor alone with the centre estimators of extract/centre_fit.hpp compiled out
// (RIDGELINE_ENABLE_CENTRE_FIT 0, set for this image by CMakeLists.txt): the size report's
// "cog only" column, the extractor as it was before issue 12.
#include "ridgeline/extract/config.hpp"

#if RIDGELINE_ENABLE_CENTRE_FIT
#error "extractor_only_cog.cpp is built with RIDGELINE_ENABLE_CENTRE_FIT=0"
#endif

namespace {
constexpr ridgeline::extractor_config with_centre(ridgeline::centre_estimator e) noexcept {
  ridgeline::extractor_config c{};
  c.centre = e;
  return c;
}
}  // namespace
static_assert(ridgeline::validate(with_centre(ridgeline::centre_estimator::peak)) == ridgeline::status::invalid_argument,
              "a build without the centre fits rejects the peak estimator");
static_assert(ridgeline::validate(with_centre(ridgeline::centre_estimator::robust)) == ridgeline::status::invalid_argument,
              "a build without the centre fits rejects the robust estimator");
static_assert(ridgeline::validate(with_centre(ridgeline::centre_estimator::cog)) == ridgeline::status::ok,
              "cog is always there");

#include "extractor_only.cpp"
