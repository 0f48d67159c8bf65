// Helpers shared by the UART and TCP tests: numbered test frames and a checking receiver.
#ifndef RIDGELINE_TESTS_PORT_STREAM_TEST_UTIL_HPP
#define RIDGELINE_TESTS_PORT_STREAM_TEST_UTIL_HPP

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "ridgeline/proto/frame.hpp"
#include "ridgeline/proto/frame_decoder.hpp"

namespace ridgeline_test_stream {

using bytes = std::vector<std::uint8_t>;

/// Payload of test frame `seq`: 4 bytes of seq, then a pattern that depends on seq and offset
/// (with zeros in it, so that COBS has work to do). 4 + (seq * 37) % max_extra bytes long.
inline bytes make_payload(std::uint32_t seq, std::size_t max_extra_bytes = 700) {
  const std::size_t n = 4 + (static_cast<std::size_t>(seq) * 37u) % max_extra_bytes;
  bytes p(n);
  for (int i = 0; i < 4; ++i) p[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(seq >> (8 * i));
  for (std::size_t i = 4; i < n; ++i)
    p[i] = (i % 11 == 0) ? 0 : static_cast<std::uint8_t>((seq * 131u + i * 7u) & 0xFFu);
  return p;
}

/// The encoded profile frame of make_payload(seq).
inline bytes make_frame(std::uint32_t seq, std::size_t max_extra_bytes = 700) {
  const bytes p = make_payload(seq, max_extra_bytes);
  bytes out(ridgeline::proto::max_encoded_frame_bytes(p.size()));
  const auto n = ridgeline::proto::encode_frame(ridgeline::proto::message_type::profile, p.data(), p.size(),
                                                out.data(), out.size());
  out.resize(n.has_value() ? n.value() : 0);
  return out;
}

/// Decodes a byte stream and checks each frame against make_payload(its seq): records the
/// sequence numbers in arrival order and counts frames whose bytes differ.
struct checking_receiver {
  std::unique_ptr<ridgeline::proto::frame_decoder<8192>> decoder =
      std::make_unique<ridgeline::proto::frame_decoder<8192>>();
  std::vector<std::uint32_t> seqs;
  std::size_t mismatched = 0;
  std::size_t max_extra_bytes = 700;

  void feed(const std::uint8_t* data, std::size_t n) {
    decoder->feed(data, n, [&](const ridgeline::proto::frame_view& f) {
      if (f.payload_bytes < 4 || f.type != ridgeline::proto::message_type::profile) {
        ++mismatched;
        return;
      }
      const std::uint32_t seq = static_cast<std::uint32_t>(f.payload[0]) | (static_cast<std::uint32_t>(f.payload[1]) << 8) |
                                (static_cast<std::uint32_t>(f.payload[2]) << 16) |
                                (static_cast<std::uint32_t>(f.payload[3]) << 24);
      const bytes want = make_payload(seq, max_extra_bytes);
      if (want.size() != f.payload_bytes || !std::equal(want.begin(), want.end(), f.payload)) ++mismatched;
      seqs.push_back(seq);
    });
  }
  /// True when seqs is exactly first, first+1, ..., first+count-1.
  bool is_run(std::uint32_t first, std::size_t count) const {
    if (seqs.size() != count) return false;
    for (std::size_t i = 0; i < count; ++i)
      if (seqs[i] != first + i) return false;
    return true;
  }
  /// True when seqs strictly increase (a subset in order, nothing twice).
  bool strictly_increasing() const {
    for (std::size_t i = 1; i < seqs.size(); ++i)
      if (seqs[i] <= seqs[i - 1]) return false;
    return true;
  }
};

}  // namespace ridgeline_test_stream

#endif  // RIDGELINE_TESTS_PORT_STREAM_TEST_UTIL_HPP
