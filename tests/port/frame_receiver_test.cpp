// The port layer's one receive model (frame_receiver.hpp): the decoder of one stream from
// memory, and framed_stream over a real pseudo-terminal (a uart on the slave) and a real
// loopback socket (a tcp_client of a tcp_server), with good, corrupted and split frames.
#include "ridgeline/port/frame_receiver.hpp"

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdint>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "ridgeline/port/tcp_server.hpp"
#include "ridgeline/port/uart.hpp"
#include "ridgeline/port/unique_fd.hpp"
#include "ridgeline/proto/frame.hpp"

namespace ridgeline_test_frame_receiver {

using ridgeline::status;
using ridgeline::port::frame_receiver;
using ridgeline::port::framed_stream;
using ridgeline::port::unique_fd;
namespace proto = ridgeline::proto;
using bytes = std::vector<std::uint8_t>;

constexpr std::int64_t ms_ns = 1000000;
constexpr std::int64_t test_limit_ns = 5000 * ms_ns;

/// An encoded command frame whose one-byte payload is `tag` (with a zero after it for COBS).
bytes command_frame(std::uint8_t tag) {
  const std::uint8_t payload[3] = {tag, 0, 0x5A};
  bytes out(proto::max_encoded_frame_bytes(sizeof payload));
  const auto n = proto::encode_frame(proto::message_type::command, payload, sizeof payload, out.data(), out.size());
  REQUIRE(n.has_value());
  out.resize(n.value());
  return out;
}

/// The same frame with one payload byte changed in flight: the CRC no longer matches.
bytes corrupted(bytes frame) {
  frame[frame.size() / 2] ^= 0x10;
  return frame;
}

/// A stream with noise, a good frame, a corrupted frame and a good frame, the last one also
/// cut in two where the test splits the stream.
bytes test_stream() {
  bytes s = {0x00, 0x13, 0x37, 0x00};  // noise between two delimiters: one rejected frame
  for (const bytes& f : {command_frame(1), corrupted(command_frame(2)), command_frame(3)})
    s.insert(s.end(), f.begin(), f.end());
  return s;
}

TEST_CASE("frame_receiver: frames from any split of the stream, bad ones counted by reason") {
  const bytes s = test_stream();
  for (std::size_t cut = 0; cut <= s.size(); ++cut) {
    CAPTURE(cut);
    frame_receiver rx;
    std::vector<std::uint8_t> tags;
    const auto on_frame = [&](const proto::frame_view& f) {
      CHECK(f.type == proto::message_type::command);
      REQUIRE(f.payload_bytes == 3);
      tags.push_back(f.payload[0]);
    };
    const std::size_t a = rx.feed(s.data(), cut, on_frame);
    const std::size_t b = rx.feed(s.data() + cut, s.size() - cut, on_frame);
    CHECK(a + b == 2);
    CHECK(tags == std::vector<std::uint8_t>{1, 3});
    CHECK(rx.counters().frames_ok == 2);
    CHECK(rx.counters().bad_crc == 1);
    CHECK(rx.rejected() == 2);  // the noise and the corrupted frame
  }
}

TEST_CASE("frame_receiver: reset drops a partial frame and keeps the counts, restart clears both") {
  const bytes good = command_frame(9);
  frame_receiver rx;
  std::size_t frames = 0;
  const auto count = [&](const proto::frame_view&) { ++frames; };
  (void)rx.feed(good.data(), good.size(), count);
  (void)rx.feed(good.data(), good.size() - 3, count);  // a frame cut off by a link reset
  rx.reset();
  (void)rx.feed(good.data(), good.size(), count);
  CHECK(frames == 2);
  CHECK(rx.counters().frames_ok == 2);
  CHECK(rx.rejected() == 0);  // the partial frame was dropped, not decoded with the next bytes
  rx.restart();
  CHECK(rx.counters().frames_ok == 0);
  (void)rx.feed(good.data(), 4, count);
  rx.restart();
  (void)rx.feed(good.data(), good.size(), count);
  CHECK(frames == 3);
  CHECK(rx.counters().frames_ok == 1);
  CHECK(rx.rejected() == 0);
}

/// Polls the stream until `want` frames arrived or the limit; returns the tags seen.
std::vector<std::uint8_t> poll_frames(framed_stream& fs, std::size_t want) {
  std::vector<std::uint8_t> tags;
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  while (tags.size() < want && ridgeline::port::monotonic_now_ns() < deadline) {
    const status s = fs.poll_once(20 * ms_ns, [&](const proto::frame_view& f) { tags.push_back(f.payload[0]); });
    if (s == status::io_error) break;
  }
  return tags;
}

/// Writes all of b to fd (non-blocking) within the test limit.
bool write_all(int fd, const std::uint8_t* p, std::size_t n) {
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  std::size_t done = 0;
  while (done < n && ridgeline::port::monotonic_now_ns() < deadline) {
    const ssize_t w = ::write(fd, p + done, n - done);
    if (w > 0) done += static_cast<std::size_t>(w);
    else if (w < 0 && errno != EAGAIN && errno != EINTR) return false;
  }
  return done == n;
}

TEST_CASE("framed_stream: a uart on a pseudo-terminal, frames written by the master in two parts") {
  unique_fd master(::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK));
  REQUIRE(master);
  REQUIRE(::grantpt(master.get()) == 0);
  REQUIRE(::unlockpt(master.get()) == 0);
  const char* slave = ::ptsname(master.get());
  REQUIRE(slave != nullptr);
  ridgeline::port::uart u;
  ridgeline::port::uart_config cfg;
  cfg.device_path = slave;
  REQUIRE(u.open(cfg) == status::ok);
  framed_stream fs(u);

  std::vector<std::uint8_t> none;
  CHECK(fs.poll_once(0, [&](const proto::frame_view& f) { none.push_back(f.payload[0]); }) == status::timeout);
  CHECK(none.empty());

  const bytes s = test_stream();
  const std::size_t cut = s.size() - 4;  // inside the last frame
  REQUIRE(write_all(master.get(), s.data(), cut));
  std::vector<std::uint8_t> tags = poll_frames(fs, 1);
  CHECK(tags == std::vector<std::uint8_t>{1});
  REQUIRE(write_all(master.get(), s.data() + cut, s.size() - cut));
  const std::vector<std::uint8_t> rest = poll_frames(fs, 1);
  tags.insert(tags.end(), rest.begin(), rest.end());
  CHECK(tags == std::vector<std::uint8_t>{1, 3});
  CHECK(fs.counters().frames_ok == 2);
  CHECK(fs.counters().bad_crc == 1);
  CHECK(fs.receiver().rejected() == 2);

  // The other end goes away: the stream reports it, no frame is made up.
  master.reset();
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  status last = status::ok;
  while (!fs.disconnected() && ridgeline::port::monotonic_now_ns() < deadline)
    last = fs.poll_once(20 * ms_ns, [&](const proto::frame_view&) { tags.push_back(0); });
  CHECK(fs.disconnected());
  CHECK(last == status::io_error);
  CHECK(fs.poll_once(0, [&](const proto::frame_view&) { tags.push_back(0); }) == status::io_error);
  CHECK(tags.size() == 2);
}

TEST_CASE("framed_stream: a tcp_client on loopback decodes what the server broadcasts") {
  ridgeline::port::tcp_server server;
  ridgeline::port::tcp_server_config cfg;
  cfg.host = "127.0.0.1";
  REQUIRE(server.open(cfg) == status::ok);
  ridgeline::port::tcp_client client;
  REQUIRE(client.connect("127.0.0.1", server.bound_port(), 2000 * ms_ns) == status::ok);
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  while (server.client_count() == 0 && ridgeline::port::monotonic_now_ns() < deadline) (void)server.poll_once(10 * ms_ns);
  REQUIRE(server.client_count() == 1);

  framed_stream fs(client);
  const bytes s = test_stream();
  // broadcast() takes whole encoded frames; the noise and the corrupted frame are bytes too.
  REQUIRE(server.broadcast(s.data(), 20) == status::ok);
  REQUIRE(server.broadcast(s.data() + 20, s.size() - 20) == status::ok);
  const std::vector<std::uint8_t> tags = poll_frames(fs, 2);
  CHECK(tags == std::vector<std::uint8_t>{1, 3});
  CHECK(fs.counters().frames_ok == 2);
  CHECK(fs.counters().bad_crc == 1);
  CHECK(fs.receiver().rejected() == 2);

  // The server's side of the same model: what the client sends is decoded per client.
  std::vector<std::uint8_t> got;
  server.set_frame_callback([&](ridgeline::port::tcp_client_id, const proto::frame_view& f) { got.push_back(f.payload[0]); });
  REQUIRE(client.send_all(s.data(), s.size(), 2000 * ms_ns) == status::ok);
  while (got.size() < 2 && ridgeline::port::monotonic_now_ns() < deadline) (void)server.poll_once(10 * ms_ns);
  CHECK(got == std::vector<std::uint8_t>{1, 3});
  CHECK(server.client_stats_at(0).rx.rejected() == 2);

  server.close();
  status last = status::ok;
  while (!fs.disconnected() && ridgeline::port::monotonic_now_ns() < deadline)
    last = fs.poll_once(20 * ms_ns, [&](const proto::frame_view&) {});
  CHECK(fs.disconnected());
  CHECK(last == status::io_error);
}

}  // namespace ridgeline_test_frame_receiver
