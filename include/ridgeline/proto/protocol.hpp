// ridgeline: the whole wire protocol (docs/protocol.md) in one include.
#ifndef RIDGELINE_PROTO_PROTOCOL_HPP
#define RIDGELINE_PROTO_PROTOCOL_HPP

#include "ridgeline/proto/cobs.hpp"
#include "ridgeline/proto/command.hpp"
#include "ridgeline/proto/command_state.hpp"
#include "ridgeline/proto/frame.hpp"
#include "ridgeline/proto/frame_decoder.hpp"
#include "ridgeline/proto/health.hpp"
#include "ridgeline/proto/measurement.hpp"
#include "ridgeline/proto/profile.hpp"
#include "ridgeline/proto/reply.hpp"
#include "ridgeline/proto/scan_end.hpp"

#endif  // RIDGELINE_PROTO_PROTOCOL_HPP
