// ridgeline-head: for tests, a head opened with a frame source and a trigger input of the
// test's own instead of those --source and --trigger name (tests/firmware/head_trigger_test.cpp:
// a fake free-running camera and edges at known times). Not used by the firmware itself.
#ifndef RIDGELINE_HEAD_HEAD_TESTING_HPP
#define RIDGELINE_HEAD_HEAD_TESTING_HPP

#include <memory>

#include "ridgeline/head/head.hpp"
#include "ridgeline/port/interfaces.hpp"
#include "ridgeline/proto/command.hpp"
#include "sources.hpp"

namespace ridgeline::head {

struct head_test_access {
  /// head::open with `source` (its calibration from o.calib_path, which is needed; o.source is
  /// ignored) and `trigger` in `mode` (external or encoder; o.trigger is ignored).
  static io::outcome open(head& h, const head_options& o, std::unique_ptr<scan_source> source,
                          std::unique_ptr<port::trigger_input> trigger, proto::trigger_mode mode);
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_HEAD_TESTING_HPP
