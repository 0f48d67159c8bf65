// The TCP server and client over real loopback sockets.
#include "ridgeline/port/tcp_server.hpp"

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <memory>
#include <string>
#include <vector>

#include <doctest/doctest.h>

#include "ridgeline/proto/command.hpp"
#include "stream_test_util.hpp"

namespace ridgeline_test_tcp_server {

using ridgeline::status;
using ridgeline::port::tcp_client;
using ridgeline::port::tcp_client_id;
using ridgeline::port::tcp_server;
using ridgeline::port::tcp_server_config;
using namespace ridgeline_test_stream;

constexpr std::int64_t ms_ns = 1000000;
constexpr std::int64_t test_limit_ns = 5000 * ms_ns;  // no wait loop in these tests runs longer
const std::string loopback = "127.0.0.1";

struct host {
  tcp_client client;
  checking_receiver rx;
  /// Reads what is there now (no waiting).
  void read_now() {
    std::uint8_t buf[8192];
    for (;;) {
      std::size_t n = 0;
      if (client.read(buf, sizeof buf, 0, n) != status::ok) return;
      rx.feed(buf, n);
    }
  }
};

tcp_server_config small_config(std::size_t max_clients = 4) {
  tcp_server_config c;
  c.host = loopback;
  c.port = 0;
  c.max_clients = max_clients;
  return c;
}

/// Runs the server and reads the hosts until done() or the limit; false on the limit.
template <typename Done>
bool pump(tcp_server& server, std::vector<host*> hosts, Done done) {
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  while (!done()) {
    if (ridgeline::port::monotonic_now_ns() > deadline) return false;
    (void)server.poll_once(1 * ms_ns);
    for (host* h : hosts) h->read_now();
  }
  return true;
}

bool connect_and_accept(tcp_server& server, host& h, int receive_buffer_bytes = 0) {
  const std::size_t before = server.server_counters().clients_accepted;
  if (h.client.connect(loopback, server.bound_port(), 2000 * ms_ns, receive_buffer_bytes) != status::ok) return false;
  return pump(server, {}, [&] { return server.server_counters().clients_accepted > before; });
}

TEST_CASE("tcp_server: binds an ephemeral port; bad addresses and ports in use are refused with a message") {
  tcp_server server;
  REQUIRE_MESSAGE(server.open(small_config()) == status::ok, std::string(server.last_error()));
  CHECK(server.bound_port() != 0);
  CHECK(server.open(small_config()) == status::out_of_order);

  tcp_server other;
  tcp_server_config same = small_config();
  same.port = server.bound_port();
  CHECK(other.open(same) == status::io_error);
  CHECK(std::string(other.last_error()).find("Address already in use") != std::string::npos);
  tcp_server_config bad = small_config();
  bad.host = "localhost:80";
  CHECK(other.open(bad) == status::invalid_argument);
  bad = small_config(0);
  CHECK(other.open(bad) == status::invalid_argument);

  tcp_client c;
  CHECK(c.connect("not-an-ip", 1, 100 * ms_ns) == status::invalid_argument);
  server.close();
  CHECK(c.connect(loopback, same.port, 1000 * ms_ns) == status::io_error);  // refused: nobody listens
  CHECK(std::string(c.last_error()).find("refused") != std::string::npos);
}

TEST_CASE("tcp_server, tcp_client: setup calls return an io::outcome with the code and the message") {
  tcp_server server;
  const ridgeline::io::outcome ok = server.open(small_config());
  CHECK(ok.ok());
  CHECK(ok.error.empty());
  const ridgeline::io::outcome again = server.open(small_config());
  CHECK(again.code == status::out_of_order);
  CHECK(again.error == std::string(server.last_error()));
  CHECK(again.error.find("already open") != std::string::npos);
  tcp_client c;
  const ridgeline::io::outcome bad = c.connect("not-an-ip", 1, 100 * ms_ns);
  CHECK(bad.code == status::invalid_argument);
  CHECK(bad.error.find("not-an-ip") != std::string::npos);
  CHECK(bad.error == std::string(c.last_error()));
}

TEST_CASE("tcp_server: 2000 profiles broadcast to 2 clients arrive once, in order, bit-identical") {
  tcp_server server;
  REQUIRE(server.open(small_config()) == status::ok);
  host a, b;
  REQUIRE(connect_and_accept(server, a));
  REQUIRE(connect_and_accept(server, b));
  CHECK(server.client_count() == 2);
  constexpr std::uint32_t frames = 2000;
  std::size_t not_ok = 0;
  for (std::uint32_t seq = 0; seq < frames; ++seq) {
    const bytes f = make_frame(seq);
    if (server.broadcast(f.data(), f.size()) != status::ok) ++not_ok;
    (void)server.poll_once(0);
    a.read_now();
    b.read_now();
  }
  CHECK(pump(server, {&a, &b}, [&] { return a.rx.seqs.size() >= frames && b.rx.seqs.size() >= frames; }));
  CHECK(not_ok == 0);
  for (host* h : {&a, &b}) {
    CHECK(h->rx.is_run(0, frames));
    CHECK(h->rx.mismatched == 0);
    CHECK(h->rx.decoder->counters().rejected() == 0);
  }
  CHECK(server.counters().frames_queued == frames);
  CHECK(server.counters().frames_dropped == 0);
  CHECK(server.server_counters().client_frames_dropped == 0);
}

// hold_writes: held frames stay in the client queues (the kernel has none of their bytes);
// hold_batch_bytes of them, or the release, write them, in order; a reply (send_to) is never
// held; poll_once writes held bytes too.
TEST_CASE("tcp_server: held writes wait in the queue until the batch size or the release, in order") {
  tcp_server server;
  REQUIRE(server.open(small_config()) == status::ok);
  host a;
  REQUIRE(connect_and_accept(server, a));
  const tcp_client_id id = server.client_stats_at(0).id;
  REQUIRE(server.client_stats(id).connected);
  server.hold_writes(true);
  std::uint32_t seq = 0;
  std::size_t held_bytes = 0;
  for (; seq < 10; ++seq) {
    const bytes f = make_frame(seq);
    REQUIRE(server.broadcast(f.data(), f.size()) == status::ok);
    held_bytes += f.size();
  }
  REQUIRE(held_bytes < tcp_server::hold_batch_bytes);
  CHECK(server.client_stats(id).bytes_sent == 0);
  CHECK(server.client_stats(id).queued_bytes == held_bytes);
  // A reply is written at once, behind what was held.
  const bytes reply = make_frame(seq++);
  REQUIRE(server.send_to(id, reply.data(), reply.size()) == status::ok);
  CHECK(server.client_stats(id).queued_bytes == 0);
  CHECK(server.client_stats(id).bytes_sent == held_bytes + reply.size());
  // Held again up to the batch size: the frame that reaches it writes the queue.
  std::size_t queued = 0;
  std::uint32_t batches = 0;
  for (std::uint32_t k = 0; k < 200; ++k, ++seq) {
    const bytes f = make_frame(seq);
    REQUIRE(server.broadcast(f.data(), f.size()) == status::ok);
    const std::size_t now_queued = server.client_stats(id).queued_bytes;
    if (now_queued < queued + f.size()) ++batches;  // written (the kernel took some or all)
    else CHECK(now_queued < tcp_server::hold_batch_bytes);
    queued = now_queued;
    a.read_now();
  }
  CHECK(batches >= 1);
  CHECK(batches <= 200 * 2000 / tcp_server::hold_batch_bytes + 2);  // far fewer writes than frames
  // The release writes what is left, and everything arrives once, in order.
  server.hold_writes(false);
  CHECK(pump(server, {&a}, [&] { return a.rx.seqs.size() >= seq; }));
  CHECK(a.rx.is_run(0, seq));
  CHECK(a.rx.mismatched == 0);
  CHECK(server.client_stats(id).queued_bytes == 0);
  // Held bytes go out at poll_once too.
  server.hold_writes(true);
  const bytes f = make_frame(seq++);
  REQUIRE(server.broadcast(f.data(), f.size()) == status::ok);
  CHECK(server.client_stats(id).queued_bytes == f.size());
  CHECK(pump(server, {&a}, [&] { return a.rx.seqs.size() >= seq; }));
  CHECK(a.rx.is_run(0, seq));
  server.hold_writes(false);
}

TEST_CASE("tcp_server: a client that never reads loses frames (counted); broadcast never stalls; the other client completes") {
  tcp_server_config cfg = small_config();
  cfg.client_queue_bytes = 32 * 1024;
  cfg.socket_send_buffer_bytes = 8 * 1024;
  tcp_server server;
  REQUIRE(server.open(cfg) == status::ok);
  host fast, slow;
  REQUIRE(connect_and_accept(server, fast));
  REQUIRE(connect_and_accept(server, slow, 4 * 1024));
  const tcp_client_id slow_id = server.client_stats_at(1).id;
  const tcp_client_id fast_id = server.client_stats_at(0).id;
  fast.rx.max_extra_bytes = 1400;
  slow.rx.max_extra_bytes = 1400;

  // 3000 frames of up to 1.4 kB (about 2 MB) in a plain loop without sleeps: the slow client's
  // socket and queue fill within the first few dozen, yet every call returns at once.
  constexpr std::uint32_t frames = 3000;
  std::size_t ok = 0, full = 0, other = 0;
  for (std::uint32_t seq = 0; seq < frames; ++seq) {
    const bytes f = make_frame(seq, 1400);
    const status s = server.broadcast(f.data(), f.size());
    if (s == status::ok) ++ok;
    else if (s == status::buffer_full) ++full;
    else ++other;
    (void)server.poll_once(0);
    fast.read_now();
  }
  CHECK(other == 0);
  CHECK(full > 0);
  CHECK(ok + full == frames);
  const auto slow_stats = server.client_stats(slow_id);
  CHECK(slow_stats.connected);
  CHECK(slow_stats.frames_dropped == full);
  CHECK(slow_stats.frames_queued + slow_stats.frames_dropped == frames);
  CHECK(slow_stats.queued_bytes <= cfg.client_queue_bytes);
  CHECK(server.client_stats(fast_id).frames_dropped == 0);
  CHECK(server.server_counters().client_frames_dropped == full);
  MESSAGE("slow client: " << slow_stats.frames_queued << " frames queued, " << slow_stats.frames_dropped << " dropped");

  CHECK(pump(server, {&fast}, [&] { return fast.rx.seqs.size() >= frames; }));
  CHECK(fast.rx.is_run(0, frames));
  CHECK(fast.rx.mismatched == 0);

  // When the slow client finally reads it gets exactly the frames queued for it: whole, in order.
  const std::uint64_t slow_queued = server.client_stats(slow_id).frames_queued;
  CHECK(pump(server, {&slow}, [&] { return slow.rx.seqs.size() >= slow_queued; }));
  CHECK(slow.rx.seqs.size() == slow_queued);
  CHECK(slow.rx.strictly_increasing());
  CHECK(slow.rx.mismatched == 0);
  CHECK(slow.rx.decoder->counters().rejected() == 0);
}

TEST_CASE("tcp_server: a client that disconnects mid-stream is detected and the others complete") {
  for (const bool reset : {false, true}) {
    CAPTURE(reset);
    tcp_server server;
    REQUIRE(server.open(small_config()) == status::ok);
    host a, b;
    REQUIRE(connect_and_accept(server, a));
    REQUIRE(connect_and_accept(server, b));
    constexpr std::uint32_t frames = 600;
    for (std::uint32_t seq = 0; seq < frames; ++seq) {
      if (seq == 200) {
        if (reset) {
          // SO_LINGER 0: close sends a reset, as a crashed or unplugged host would (eventually).
          linger l{1, 0};
          ::setsockopt(b.client.native_handle(), SOL_SOCKET, SO_LINGER, &l, sizeof l);
        }
        b.client.close();
      }
      const bytes f = make_frame(seq);
      const status s = server.broadcast(f.data(), f.size());
      CHECK((s == status::ok || s == status::buffer_full));
      (void)server.poll_once(0);
      a.read_now();
    }
    CHECK(pump(server, {&a}, [&] {
      return a.rx.seqs.size() >= frames && server.client_count() == 1;
    }));
    CHECK(a.rx.is_run(0, frames));
    CHECK(a.rx.mismatched == 0);
    const auto c = server.server_counters();
    CHECK(c.clients_closed + c.clients_dropped == 1);
    CHECK(server.client_count() == 1);

    // The server keeps serving: a new client takes the free slot.
    host d;
    REQUIRE(connect_and_accept(server, d));
    const bytes f = make_frame(frames);
    CHECK(server.broadcast(f.data(), f.size()) == status::ok);
    CHECK(pump(server, {&a, &d}, [&] { return d.rx.seqs.size() == 1 && a.rx.seqs.size() == frames + 1; }));
  }
}

TEST_CASE("tcp_server: a client joining late receives whole frames from the point it joined") {
  tcp_server server;
  REQUIRE(server.open(small_config()) == status::ok);
  host a, late;
  REQUIRE(connect_and_accept(server, a));
  for (std::uint32_t seq = 0; seq < 300; ++seq) {
    const bytes f = make_frame(seq);
    REQUIRE(server.broadcast(f.data(), f.size()) == status::ok);
    (void)server.poll_once(0);
    a.read_now();
  }
  REQUIRE(connect_and_accept(server, late));
  for (std::uint32_t seq = 300; seq < 600; ++seq) {
    const bytes f = make_frame(seq);
    REQUIRE(server.broadcast(f.data(), f.size()) == status::ok);
    (void)server.poll_once(0);
    a.read_now();
    late.read_now();
  }
  CHECK(pump(server, {&a, &late}, [&] { return a.rx.seqs.size() >= 600 && late.rx.seqs.size() >= 300; }));
  CHECK(a.rx.is_run(0, 600));
  CHECK(late.rx.is_run(300, 300));
  CHECK(late.rx.decoder->counters().rejected() == 0);
  CHECK(late.rx.mismatched == 0);
}

TEST_CASE("tcp_server: clients beyond max_clients are refused and counted; the others keep streaming") {
  tcp_server server;
  REQUIRE(server.open(small_config(2)) == status::ok);
  host a, b, extra;
  REQUIRE(connect_and_accept(server, a));
  REQUIRE(connect_and_accept(server, b));
  REQUIRE(extra.client.connect(loopback, server.bound_port(), 2000 * ms_ns) == status::ok);  // the backlog takes it
  CHECK(pump(server, {}, [&] { return server.server_counters().clients_refused == 1; }));
  CHECK(server.client_count() == 2);
  // The refused client sees the connection end.
  std::uint8_t buf[16];
  std::size_t n = 0;
  CHECK(extra.client.read(buf, sizeof buf, 2000 * ms_ns, n) == status::io_error);
  CHECK(extra.client.disconnected());
  const bytes f = make_frame(5);
  CHECK(server.broadcast(f.data(), f.size()) == status::ok);
  CHECK(pump(server, {&a, &b}, [&] { return a.rx.seqs.size() == 1 && b.rx.seqs.size() == 1; }));
}

TEST_CASE("tcp_server: commands from a client reach the callback; bad bytes are counted and decoding recovers") {
  tcp_server server;
  REQUIRE(server.open(small_config()) == status::ok);
  struct seen {
    tcp_client_id id;
    ridgeline::proto::message_type type;
    std::vector<std::uint8_t> payload;
  };
  std::vector<seen> got;
  server.set_frame_callback([&](tcp_client_id id, const ridgeline::proto::frame_view& f) {
    got.push_back({id, f.type, std::vector<std::uint8_t>(f.payload, f.payload + f.payload_bytes)});
    // The head answers: a reply frame to the sender only.
    const std::uint8_t reply_payload[] = {f.payload[0], f.payload[1], 0x00, 0x00};
    std::uint8_t out[64];
    const auto n = ridgeline::proto::encode_frame(ridgeline::proto::message_type::reply, reply_payload,
                                                  sizeof reply_payload, out, sizeof out);
    if (n) (void)server.send_to(id, out, n.value());
  });
  host a, b;
  REQUIRE(connect_and_accept(server, a));
  REQUIRE(connect_and_accept(server, b));
  const tcp_client_id a_id = server.client_stats_at(0).id;

  auto command_frame = [](std::uint16_t command_id, ridgeline::proto::command_code code) {
    ridgeline::proto::command cmd{};
    cmd.command_id = command_id;
    cmd.code = code;
    cmd.exposure_us = 250;
    bytes out(128);
    const auto n = ridgeline::proto::encode_command(cmd, out.data(), out.size());
    out.resize(n ? n.value() : 0);
    return out;
  };
  const bytes start = command_frame(7, ridgeline::proto::command_code::start);
  bytes exposure = command_frame(8, ridgeline::proto::command_code::set_exposure);
  bytes corrupted = command_frame(9, ridgeline::proto::command_code::set_exposure);
  corrupted[3] = static_cast<std::uint8_t>(corrupted[3] ^ 0x21);
  const std::uint8_t noise[] = {0x01, 0x02, 0x03, 0x00};
  REQUIRE(a.client.send_all(start.data(), start.size(), 2000 * ms_ns) == status::ok);
  REQUIRE(a.client.send_all(noise, sizeof noise, 2000 * ms_ns) == status::ok);
  REQUIRE(a.client.send_all(corrupted.data(), corrupted.size(), 2000 * ms_ns) == status::ok);
  // The last command arrives split in two writes: TCP segment boundaries mean nothing.
  REQUIRE(a.client.send_all(exposure.data(), 3, 2000 * ms_ns) == status::ok);
  REQUIRE(pump(server, {}, [&] { return got.size() == 1; }));
  REQUIRE(a.client.send_all(exposure.data() + 3, exposure.size() - 3, 2000 * ms_ns) == status::ok);
  CHECK(pump(server, {}, [&] { return got.size() == 2; }));
  REQUIRE(got.size() == 2);
  CHECK(got[0].id == a_id);
  CHECK(got[0].type == ridgeline::proto::message_type::command);
  CHECK(got[0].payload[0] == 7);
  CHECK(got[1].payload[0] == 8);
  const auto rx = server.client_stats(a_id).rx;
  CHECK(rx.frames_ok == 2);
  CHECK(rx.rejected() == 2);  // the noise and the corrupted command

  // Replies go to the sender only.
  struct reply_reader {
    std::unique_ptr<ridgeline::port::frame_receiver> dec = std::make_unique<ridgeline::port::frame_receiver>();
    std::vector<std::uint8_t> ids;
  } replies;
  const std::int64_t deadline = ridgeline::port::monotonic_now_ns() + test_limit_ns;
  std::uint8_t buf[256];
  while (replies.ids.size() < 2 && ridgeline::port::monotonic_now_ns() < deadline) {
    (void)server.poll_once(0);
    std::size_t n = 0;
    if (a.client.read(buf, sizeof buf, 10 * ms_ns, n) == status::ok)
      replies.dec->feed(buf, n, [&](const ridgeline::proto::frame_view& f) {
        if (f.type == ridgeline::proto::message_type::reply) replies.ids.push_back(f.payload[0]);
      });
  }
  CHECK(replies.ids == std::vector<std::uint8_t>{7, 8});
  std::size_t n = 0;
  CHECK(b.client.read(buf, sizeof buf, 50 * ms_ns, n) == status::timeout);
  CHECK(server.send_to(0xFFFF0000u, buf, 1) == status::not_found);
}

}  // namespace ridgeline_test_tcp_server
