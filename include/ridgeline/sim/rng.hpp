// ridgeline: a small deterministic random generator for the frame simulator.
//
// xoshiro256** (Blackman and Vigna) seeded through splitmix64. The integer stream, and therefore
// uniform01(), is bit-identical on every platform and compiler: it is defined by 64-bit integer
// arithmetic and one exact conversion. normal() goes through std::log and std::sqrt; sqrt is
// correctly rounded by IEEE 754, log is not required to be, so two C libraries may differ in the
// last bit of a normal deviate (see stripe_frame.hpp for what that means for rendered frames).
#ifndef RIDGELINE_SIM_RNG_HPP
#define RIDGELINE_SIM_RNG_HPP

#include <cmath>
#include <cstdint>

namespace ridgeline::sim {

/// One step of splitmix64: advances `state` by the golden-ratio increment and returns the mixed
/// value. Used to expand a 64-bit seed into generator state and to derive independent sub-seeds.
constexpr std::uint64_t splitmix64_next(std::uint64_t& state) noexcept {
  state += 0x9e3779b97f4a7c15ull;
  std::uint64_t z = state;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

/// A deterministic pseudo-random generator: the same seed gives the same sequence everywhere.
/// Not for cryptography. Period 2^256 - 1; the 256-bit state is never all zero.
class rng {
 public:
  /// Seeds the four state words with four successive splitmix64 outputs of `seed`.
  constexpr explicit rng(std::uint64_t seed) noexcept {
    std::uint64_t sm = seed;
    for (auto& word : s_) word = splitmix64_next(sm);
  }

  /// The next 64 random bits (xoshiro256**).
  constexpr std::uint64_t next_u64() noexcept {
    const std::uint64_t out = rotl(s_[1] * 5u, 7) * 9u;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return out;
  }

  /// The next 32 random bits (the high half of next_u64(), the better-mixed half).
  constexpr std::uint32_t next_u32() noexcept { return static_cast<std::uint32_t>(next_u64() >> 32); }

  /// A uniform integer in [0, bound) without modulo bias (Lemire's multiply-and-reject).
  /// Returns 0 when bound is 0.
  constexpr std::uint32_t uniform_below(std::uint32_t bound) noexcept {
    if (bound == 0u) return 0u;
    std::uint64_t m = static_cast<std::uint64_t>(next_u32()) * bound;
    std::uint32_t low = static_cast<std::uint32_t>(m);
    if (low < bound) {
      const std::uint32_t threshold = static_cast<std::uint32_t>(0u - bound) % bound;
      while (low < threshold) {
        m = static_cast<std::uint64_t>(next_u32()) * bound;
        low = static_cast<std::uint32_t>(m);
      }
    }
    return static_cast<std::uint32_t>(m >> 32);
  }

  /// A uniform integer in [lo, hi] (both inclusive). Returns lo when hi <= lo.
  constexpr std::int32_t uniform_int(std::int32_t lo, std::int32_t hi) noexcept {
    if (hi <= lo) return lo;
    const std::int64_t span = static_cast<std::int64_t>(hi) - lo + 1;
    if (span > 0xffffffffll) return static_cast<std::int32_t>(lo + static_cast<std::int64_t>(next_u32()));
    return static_cast<std::int32_t>(lo + static_cast<std::int64_t>(
                                              uniform_below(static_cast<std::uint32_t>(span))));
  }

  /// A uniform double in [0, 1) with 53 random bits; exact, so bit-identical on every platform.
  constexpr double uniform01() noexcept {
    return static_cast<double>(next_u64() >> 11) * (1.0 / 9007199254740992.0);  // 2^-53
  }

  /// A uniform double in [lo, hi) (lo + (hi - lo) * uniform01()).
  constexpr double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform01(); }

  /// A standard normal deviate (mean 0, standard deviation 1), Marsaglia's polar method. Each
  /// accepted pair yields two deviates; the second is cached and returned by the next call.
  double normal() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0.0;
    double v = 0.0;
    double r2 = 0.0;
    do {
      u = 2.0 * uniform01() - 1.0;
      v = 2.0 * uniform01() - 1.0;
      r2 = u * u + v * v;
    } while (r2 >= 1.0 || r2 == 0.0);
    const double scale = std::sqrt(-2.0 * std::log(r2) / r2);
    spare_ = v * scale;
    has_spare_ = true;
    return u * scale;
  }

  /// A normal deviate with the given mean and standard deviation (same unit as both).
  double normal(double mean, double std_dev) noexcept { return mean + std_dev * normal(); }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) noexcept {
    return (x << k) | (x >> (64 - k));
  }

  std::uint64_t s_[4] = {};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace ridgeline::sim

#endif  // RIDGELINE_SIM_RNG_HPP
