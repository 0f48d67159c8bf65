// unique_fd, the port layer's file-descriptor owner, on real pipe descriptors: whether a
// number is still open is asked of the kernel (fcntl F_GETFD fails with EBADF once it is closed).
#include "ridgeline/port/unique_fd.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <optional>
#include <type_traits>
#include <utility>

#include <doctest/doctest.h>

namespace ridgeline_test_unique_fd {

using ridgeline::port::unique_fd;

static_assert(!std::is_copy_constructible_v<unique_fd> && !std::is_copy_assignable_v<unique_fd>,
              "one owner per descriptor: unique_fd must not copy");
static_assert(std::is_nothrow_move_constructible_v<unique_fd> && std::is_nothrow_move_assignable_v<unique_fd>,
              "unique_fd must move without throwing (it lives in vectors of slots)");

bool is_open(int fd) { return ::fcntl(fd, F_GETFD) != -1; }
bool is_closed(int fd) {
  errno = 0;
  return ::fcntl(fd, F_GETFD) == -1 && errno == EBADF;
}

/// A fresh pipe: two open descriptors.
struct pipe_fds {
  int r = -1, w = -1;
  pipe_fds() {
    int p[2] = {-1, -1};
    REQUIRE(::pipe2(p, O_CLOEXEC) == 0);
    r = p[0];
    w = p[1];
  }
};

TEST_CASE("unique_fd: empty by default and for a negative number; closes what it owns") {
  const unique_fd none;
  CHECK(none.get() == -1);
  CHECK_FALSE(none.is_valid());
  CHECK_FALSE(static_cast<bool>(none));
  const unique_fd failed(-5);  // e.g. what a failed ::open returned
  CHECK(failed.get() == -1);

  const pipe_fds p;
  {
    const unique_fd r(p.r);
    const unique_fd w(p.w);
    CHECK(r.get() == p.r);
    CHECK(r.is_valid());
    CHECK(is_open(p.r));
    CHECK(is_open(p.w));
  }
  CHECK(is_closed(p.r));
  CHECK(is_closed(p.w));
}

TEST_CASE("unique_fd: a move hands the descriptor on and the moved-from owner closes nothing") {
  const pipe_fds p;
  unique_fd w(p.w);
  {
    unique_fd a(p.r);
    unique_fd b(std::move(a));
    CHECK(a.get() == -1);  // NOLINT(bugprone-use-after-move): the state after a move is specified
    CHECK(b.get() == p.r);
    {
      const unique_fd gone(std::move(a));  // moving an empty owner: still nothing
      CHECK(gone.get() == -1);
    }
    CHECK(is_open(p.r));
    unique_fd c;
    c = std::move(b);
    CHECK(b.get() == -1);  // NOLINT(bugprone-use-after-move)
    CHECK(c.get() == p.r);
    CHECK(is_open(p.r));
  }
  CHECK(is_closed(p.r));

  w.reset();
  CHECK(is_closed(p.w));
}

TEST_CASE("unique_fd: a moved-from owner destroyed later cannot close the number's next owner") {
  const pipe_fds p;
  const unique_fd keep_w(p.w);
  std::optional<unique_fd> moved_from(std::in_place, p.r);
  unique_fd owner(std::move(*moved_from));
  owner.reset();
  REQUIRE(is_closed(p.r));
  // POSIX gives a new descriptor the lowest free number: p.r's.
  int fds[2] = {-1, -1};
  REQUIRE(::pipe2(fds, O_CLOEXEC) == 0);
  const unique_fd next_r(fds[0]), next_w(fds[1]);
  CHECK(fds[0] == p.r);
  moved_from.reset();  // the moved-from owner's destructor runs now
  CHECK(is_open(fds[0]));
}

TEST_CASE("unique_fd: move assignment closes the descriptor it held; self-assignment keeps it") {
  const pipe_fds p;
  unique_fd a(p.r);
  unique_fd b(p.w);
  a = std::move(b);  // p.r closed, a owns p.w
  CHECK(is_closed(p.r));
  CHECK(a.get() == p.w);
  CHECK(is_open(p.w));
  unique_fd& same = a;
  a = std::move(same);
  CHECK(a.get() == p.w);
  CHECK(is_open(p.w));
}

TEST_CASE("unique_fd: release gives the descriptor up open; reset closes and takes another") {
  const pipe_fds p;
  unique_fd a(p.r);
  const int released = a.release();
  CHECK(released == p.r);
  CHECK(a.get() == -1);
  a.reset();  // owns nothing: closes nothing
  CHECK(is_open(p.r));
  CHECK(::close(released) == 0);
  CHECK(is_closed(p.r));

  unique_fd w(p.w);
  w.reset(p.w);  // the same number again: kept, not closed
  CHECK(is_open(p.w));
  const pipe_fds q;
  w.reset(q.w);  // another one: the old one closes
  CHECK(is_closed(p.w));
  CHECK(w.get() == q.w);
  w.reset(-3);
  CHECK(is_closed(q.w));
  CHECK(w.get() == -1);
  CHECK(::close(q.r) == 0);
}

}  // namespace ridgeline_test_unique_fd
