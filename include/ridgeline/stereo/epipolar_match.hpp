// ridgeline: matching the crossings of both cameras by the epipolar constraint and the grid
// topology (issue 14, item 4; the seed's "epipolar constraint matching", seed section 2.3.4).
//
// Why topology: with a horizontal baseline, every crossing of one horizontal strip lies near the
// same epipolar line (exactly on it when the projector's centre lies on the baseline), so the
// epipolar distance alone cannot tell the crossings of a strip apart; the seed does not say how
// it resolves this. Within one connected grid component (grid/topology.hpp) the index offset
// (i_B - i_A, j_B - j_A) to the partner's component is one constant, so it is chosen once per
// component, by a vote.
//
// The algorithm, run once from left to right and once from right to left (A -> B):
//  1. Candidates: every pair (l, r) of valid points with both epipolar distances (of r from the
//     line E x_l in the right image, of l from E^T x_r in the left image, in pixels of that
//     image: normalised distance x the geometric mean focal length) at most max_epipolar_px, and
//     whose ray depth (left camera Z) lies in [z_min_mm, z_max_mm]. Their RMS distance is the
//     pair's residual. At most MaxCandidates pairs (more: candidate_overflow).
//  2. Per component of A, largest first: every candidate (a, b) with b in a component of B votes
//     for the hypothesis (i_b - i_a, j_b - j_a, component of b); each hypothesis collects votes
//     (its supporting points of A) and the sum of squared residuals. The competitors are the
//     hypotheses with at least vote_margin x the best vote count. If there is only one, or the
//     lowest-RMS competitor is clearly better than the next (next RMS >= ambiguity_ratio x
//     max(its RMS, residual_floor_px)), that offset is taken: each point of the component is
//     paired with its candidate at the offset (no_partner_at_offset where there is none).
//     Otherwise the component is ambiguous (ambiguous_offset, counted per component): this is
//     the case a depth range wider than one grid spacing of disparity meets when the strips lie
//     along the epipolar lines; it is counted, not guessed. Points left over (a component that
//     spans two components of B) vote again, up to four rounds.
//     A hypothesis needs min_votes votes; smaller components go to step 3.
//     Consistency: where the chosen offset predicts a partner (i, j) that the other image has in
//     that component but that is not a candidate, the offset contradicts the geometry; more
//     such points than max_contradiction_fraction of the matched ones (and at least 2) make the
//     component inconsistent (a topology error, typically a link across a depth discontinuity
//     that looks regular): none of its points is matched (inconsistent_component, counted).
//  3. Points outside any component (or in one too small to vote): matched only when they have
//     exactly one candidate (ambiguous_epipolar when more).
//  4. One-to-one: a point of B is given to one point of A at most (partner_taken for the
//     others). Left-right check: a pair is kept when both directions chose it
//     (left_right_mismatch otherwise).
// Every point of both images gets a reason (unmatched_reason::matched for the pairs), and the
// reasons are counted per image (match_stats). Cost: O(n_l n_r) epipolar tests, then O(candidates
// x hypotheses) per component; ~250 crossings a side take well under a millisecond.
#ifndef RIDGELINE_STEREO_EPIPOLAR_MATCH_HPP
#define RIDGELINE_STEREO_EPIPOLAR_MATCH_HPP

#include <cmath>
#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "ridgeline/core/status.hpp"
#include "ridgeline/grid/topology.hpp"
#include "ridgeline/grid/types.hpp"
#include "ridgeline/stereo/stereo_rig.hpp"
#include "ridgeline/stereo/triangulate.hpp"
#include "ridgeline/stereo/undistort.hpp"

namespace ridgeline {
namespace stereo {

/// Why a crossing has no partner in the other image (matched for those that have one).
enum class unmatched_reason : std::uint8_t {
  matched = 0,
  not_valid,             ///< not refined (refine_outcome) or not undistortable (normalized_point::valid)
  no_candidate,          ///< nothing within max_epipolar_px and the depth range: not seen by the other camera
  ambiguous_offset,      ///< its component's index offset is ambiguous within the depth range
  ambiguous_epipolar,    ///< no usable component and more than one candidate on its epipolar line
  no_partner_at_offset,  ///< its component's offset is known, but the other image has no candidate there
  partner_taken,         ///< its partner was already given to another point (one-to-one)
  left_right_mismatch,   ///< the other direction chose differently
  candidate_overflow,    ///< the candidate store was full before this point's candidates
  inconsistent_component,///< its component contradicts one offset (a topology error): not trusted
};
inline constexpr int unmatched_reason_count = 10;

constexpr const char* to_string(unmatched_reason r) noexcept {
  switch (r) {
    case unmatched_reason::matched: return "matched";
    case unmatched_reason::not_valid: return "not valid";
    case unmatched_reason::no_candidate: return "no candidate";
    case unmatched_reason::ambiguous_offset: return "ambiguous component offset";
    case unmatched_reason::ambiguous_epipolar: return "ambiguous on the epipolar line";
    case unmatched_reason::no_partner_at_offset: return "no partner at the component offset";
    case unmatched_reason::partner_taken: return "partner taken";
    case unmatched_reason::left_right_mismatch: return "left-right mismatch";
    case unmatched_reason::candidate_overflow: return "candidate overflow";
    case unmatched_reason::inconsistent_component: return "inconsistent component";
  }
  return "unknown";
}

/// Matching parameters (see the header comment for their use).
struct match_config {
  double max_epipolar_px = 2.0;     ///< > 0
  double z_min_mm = 300.0;          ///< left camera depth range: 0 < z_min_mm < z_max_mm
  double z_max_mm = 3000.0;
  std::int32_t min_votes = 3;       ///< >= 1
  double vote_margin = 0.8;         ///< (0, 1]
  double ambiguity_ratio = 3.0;     ///< >= 1
  double residual_floor_px = 0.1;   ///< >= 0: residuals below it count as equal
  /// A component is inconsistent when more of its points than this fraction of its matched ones
  /// (and at least 2) contradict its offset: the other image has a crossing at the predicted
  /// (i, j) in the chosen component, but it is not a candidate. [0, 1]
  double max_contradiction_fraction = 0.05;
};

/// One camera's crossings for the matcher: normalised points (stereo/undistort.hpp) and,
/// optionally, their topology (grid/topology.hpp; nodes and component both null: no topology,
/// every point then goes through the unique-candidate rule).
struct match_input {
  const normalized_point* points = nullptr;
  std::size_t count = 0;
  const grid::grid_node* nodes = nullptr;
  const std::int32_t* component = nullptr;
};

/// One matched pair: indices into both inputs.
struct stereo_match {
  std::int32_t left = -1;
  std::int32_t right = -1;
  float epipolar_px = 0.0f;  ///< the pair's RMS epipolar distance
  float depth_mm = 0.0f;     ///< the rays' closest-approach depth (left camera Z)
};

/// What match() found. left[r] and right[r] count the points of each image with reason r
/// (left[matched] == right[matched] == matches); each array sums to its image's point count.
struct match_stats {
  std::uint32_t left[unmatched_reason_count] = {};
  std::uint32_t right[unmatched_reason_count] = {};
  std::uint32_t matches = 0;
  std::uint32_t candidate_pairs = 0;
  std::uint32_t candidate_overflow = 0;        ///< pairs that did not fit
  std::uint32_t ambiguous_components_left = 0; ///< left components left unmatched as ambiguous
  std::uint32_t ambiguous_components_right = 0;
  std::uint32_t hypothesis_overflow = 0;       ///< offset hypotheses beyond the vote table
  std::uint32_t inconsistent_components_left = 0;  ///< left components rejected as inconsistent
  std::uint32_t inconsistent_components_right = 0;
};

/// The matcher with storage for Capacity points per image and MaxCandidates candidate pairs
/// (about 60 bytes per point and 12 per pair). Place it statically or on a large enough stack.
template <std::size_t Capacity, std::size_t MaxCandidates = 8 * Capacity>
class epipolar_matcher {
  static_assert(Capacity > 0 && Capacity < 0x7fffffff && MaxCandidates > 0,
                "epipolar_matcher<Capacity, MaxCandidates>: both capacities must be positive.");
  static constexpr int max_hypotheses = 64;

 public:
  /// Matches left and right (the rig's cameras, left frame as world).
  /// Returns:
  ///  - ok: matches(), left_reason(), right_reason() and stats() hold the result;
  ///  - invalid_argument: a config outside its range, null points with count > 0, or only one
  ///    of nodes / component given (no result);
  ///  - too_large: more points than Capacity in either image (no result).
  [[nodiscard]] status match(const stereo_rig& rig, const match_input& left, const match_input& right,
                             const match_config& cfg) noexcept {
    count_ = 0;
    n_[0] = n_[1] = 0;
    stats_ = match_stats{};
    if (!(cfg.max_epipolar_px > 0.0) || !(cfg.z_min_mm > 0.0) || !(cfg.z_max_mm > cfg.z_min_mm) ||
        cfg.min_votes < 1 || !(cfg.vote_margin > 0.0 && cfg.vote_margin <= 1.0) ||
        !(cfg.ambiguity_ratio >= 1.0) || !(cfg.residual_floor_px >= 0.0) ||
        !(cfg.max_contradiction_fraction >= 0.0 && cfg.max_contradiction_fraction <= 1.0))
      return status::invalid_argument;
    const match_input* in[2] = {&left, &right};
    for (const match_input* s : in) {
      if (s->count > 0 && s->points == nullptr) return status::invalid_argument;
      if ((s->nodes == nullptr) != (s->component == nullptr)) return status::invalid_argument;
      if (s->count > Capacity) return status::too_large;
    }
    in_[0] = left;
    in_[1] = right;
    n_[0] = static_cast<std::int32_t>(left.count);
    n_[1] = static_cast<std::int32_t>(right.count);
    cfg_ = cfg;
    find_candidates(rig);
    for (int s = 0; s < 2; ++s)
      one_way(s, s == 0 ? stats_.ambiguous_components_left : stats_.ambiguous_components_right,
              s == 0 ? stats_.inconsistent_components_left : stats_.inconsistent_components_right);
    // Left-right check and the final reasons.
    for (std::int32_t l = 0; l < n_[0]; ++l) {
      const std::int32_t r = partner_[0][l];
      if (r < 0) continue;
      if (partner_[1][r] == l) {
        stereo_match& m = matches_[count_++];
        m.left = l;
        m.right = r;
        m.epipolar_px = cand_res_[pair_of_[0][l]];
        m.depth_mm = cand_depth_[pair_of_[0][l]];
      } else {
        reason_[0][l] = unmatched_reason::left_right_mismatch;
      }
    }
    for (std::int32_t r = 0; r < n_[1]; ++r) {
      const std::int32_t l = partner_[1][r];
      if (l >= 0 && partner_[0][l] != r) reason_[1][r] = unmatched_reason::left_right_mismatch;
    }
    for (int s = 0; s < 2; ++s) {
      std::uint32_t* counts = s == 0 ? stats_.left : stats_.right;
      for (std::int32_t a = 0; a < n_[s]; ++a) {
        if (reason_[s][a] == unmatched_reason::left_right_mismatch) partner_[s][a] = -1;
        counts[static_cast<int>(reason_[s][a])] += 1;
      }
    }
    stats_.matches = static_cast<std::uint32_t>(count_);
    return status::ok;
  }

  std::size_t match_count() const noexcept { return count_; }
  const stereo_match* matches() const noexcept { return matches_; }
  const stereo_match& match_at(std::size_t k) const noexcept { return matches_[k]; }
  /// Why left point k is unmatched (matched when it is).
  unmatched_reason left_reason(std::size_t k) const noexcept { return reason_[0][k]; }
  unmatched_reason right_reason(std::size_t k) const noexcept { return reason_[1][k]; }
  /// The partner of left point k in the right image, or -1 (after the left-right check).
  std::int32_t left_partner(std::size_t k) const noexcept { return partner_[0][k]; }
  std::int32_t right_partner(std::size_t k) const noexcept { return partner_[1][k]; }
  const match_stats& stats() const noexcept { return stats_; }

 private:
  struct hypothesis {
    std::int32_t di, dj, component, votes;
    double sum_sq;
  };

  // Candidate pairs in left order; the right image reads them through a permutation.
  void find_candidates(const stereo_rig& rig) noexcept {
    const calib::pose& rl = rig.right_from_left;
    const Eigen::Matrix3d E = essential_matrix(rl);
    const double fl = std::sqrt(rig.left.camera.fx_px * rig.left.camera.fy_px);
    const double fr = std::sqrt(rig.right.camera.fx_px * rig.right.camera.fy_px);
    std::int32_t m = 0;
    for (int s = 0; s < 2; ++s)
      for (std::int32_t a = 0; a < n_[s]; ++a) {
        partner_[s][a] = -1;
        pair_of_[s][a] = -1;
        reason_[s][a] = in_[s].points[a].valid ? unmatched_reason::no_candidate : unmatched_reason::not_valid;
      }
    for (std::int32_t r = 0; r <= n_[1]; ++r) start_[1][r] = 0;
    for (std::int32_t l = 0; l < n_[0]; ++l) {
      start_[0][l] = m;
      const normalized_point& pl = in_[0].points[l];
      if (!pl.valid) continue;
      const Eigen::Vector3d xl(pl.x, pl.y, 1.0);
      const Eigen::Vector3d line_r = E * xl;
      const double norm_r = line_r.head<2>().norm();
      if (!(norm_r > 0.0)) continue;
      for (std::int32_t r = 0; r < n_[1]; ++r) {
        const normalized_point& pr = in_[1].points[r];
        if (!pr.valid) continue;
        const Eigen::Vector3d xr(pr.x, pr.y, 1.0);
        const double c = xr.dot(line_r);
        const double dr = std::fabs(c) / norm_r * fr;
        if (!(dr <= cfg_.max_epipolar_px)) continue;
        const Eigen::Vector3d line_l = E.transpose() * xr;
        const double norm_l = line_l.head<2>().norm();
        const double dl = norm_l > 0.0 ? std::fabs(c) / norm_l * fl : 1e300;
        if (!(dl <= cfg_.max_epipolar_px)) continue;
        const double z = ray_depth_mm(rl, xl, xr);
        if (!(z >= cfg_.z_min_mm && z <= cfg_.z_max_mm)) continue;
        if (m >= static_cast<std::int32_t>(MaxCandidates)) {
          ++stats_.candidate_overflow;
          reason_[0][l] = unmatched_reason::candidate_overflow;
          reason_[1][r] = unmatched_reason::candidate_overflow;
          continue;
        }
        cand_[0][m] = l;
        cand_[1][m] = r;
        cand_res_[m] = static_cast<float>(std::sqrt(0.5 * (dl * dl + dr * dr)));
        cand_depth_[m] = static_cast<float>(z);
        ++start_[1][r + 1];
        ++m;
      }
    }
    start_[0][n_[0]] = m;
    stats_.candidate_pairs = static_cast<std::uint32_t>(m);
    // Left lists are the identity ranges; right lists by counting sort.
    for (std::int32_t k = 0; k < m; ++k) list_[0][k] = k;
    for (std::int32_t r = 0; r < n_[1]; ++r) start_[1][r + 1] += start_[1][r];
    for (std::int32_t r = 0; r < n_[1]; ++r) fill_[r] = start_[1][r];
    for (std::int32_t k = 0; k < m; ++k) list_[1][fill_[cand_[1][k]]++] = k;
  }

  std::int32_t candidates_of(int s, std::int32_t a) const noexcept { return start_[s][a + 1] - start_[s][a]; }

  // A = side s, B = the other. Fills partner_[s], pair_of_[s] and reason_[s].
  // B's points in a component, sorted by (component, j, i), for the lookup of a predicted
  // partner: Shell sort of indices into sorted_.
  bool key_less(const match_input& B, std::int32_t x, std::int32_t y) const noexcept {
    if (B.component[x] != B.component[y]) return B.component[x] < B.component[y];
    if (B.nodes[x].j != B.nodes[y].j) return B.nodes[x].j < B.nodes[y].j;
    return B.nodes[x].i < B.nodes[y].i;
  }
  void sort_other(int o) noexcept {
    const match_input& B = in_[o];
    sorted_count_ = 0;
    for (std::int32_t b = 0; b < n_[o]; ++b)
      if (B.component[b] >= 0) sorted_[sorted_count_++] = b;
    for (std::int32_t gap = sorted_count_ / 2; gap > 0; gap /= 2)
      for (std::int32_t x = gap; x < sorted_count_; ++x) {
        const std::int32_t moving = sorted_[x];
        std::int32_t y = x;
        while (y >= gap && key_less(B, moving, sorted_[y - gap])) {
          sorted_[y] = sorted_[y - gap];
          y -= gap;
        }
        sorted_[y] = moving;
      }
  }
  /// True when B has a point at (component, i, j).
  bool other_has(int o, std::int32_t component, std::int32_t i, std::int32_t j) const noexcept {
    const match_input& B = in_[o];
    std::int32_t lo = 0, hi = sorted_count_;
    while (lo < hi) {
      const std::int32_t mid = (lo + hi) / 2;
      const std::int32_t b = sorted_[mid];
      const bool less = B.component[b] != component ? B.component[b] < component
                        : B.nodes[b].j != j         ? B.nodes[b].j < j
                                                    : B.nodes[b].i < i;
      if (less) lo = mid + 1;
      else hi = mid;
    }
    if (lo >= sorted_count_) return false;
    const std::int32_t b = sorted_[lo];
    return B.component[b] == component && B.nodes[b].i == i && B.nodes[b].j == j;
  }

  void one_way(int s, std::uint32_t& ambiguous_components, std::uint32_t& inconsistent_components) noexcept {
    const int o = 1 - s;
    const match_input& A = in_[s];
    const match_input& B = in_[o];
    for (std::int32_t b = 0; b < n_[o]; ++b) taken_[b] = 0;
    for (std::int32_t a = 0; a < n_[s]; ++a)
      if (reason_[s][a] != unmatched_reason::not_valid && reason_[s][a] != unmatched_reason::candidate_overflow)
        reason_[s][a] = candidates_of(s, a) > 0 ? unmatched_reason::ambiguous_epipolar : unmatched_reason::no_candidate;
    if (A.nodes != nullptr && B.nodes != nullptr) {
      // Components of A, members grouped by counting sort, visited largest first.
      std::int32_t k_count = 0;
      for (std::int32_t a = 0; a < n_[s]; ++a)
        if (A.component[a] >= k_count) k_count = A.component[a] + 1;
      if (k_count > n_[s]) k_count = n_[s];
      for (std::int32_t c = 0; c <= k_count; ++c) cstart_[c] = 0;
      for (std::int32_t a = 0; a < n_[s]; ++a)
        if (A.component[a] >= 0 && A.component[a] < k_count) ++cstart_[A.component[a] + 1];
      for (std::int32_t c = 0; c < k_count; ++c) cstart_[c + 1] += cstart_[c];
      for (std::int32_t c = 0; c < k_count; ++c) fill_[c] = cstart_[c];
      for (std::int32_t a = 0; a < n_[s]; ++a)
        if (A.component[a] >= 0 && A.component[a] < k_count) members_[fill_[A.component[a]]++] = a;
      for (std::int32_t c = 0; c < k_count; ++c) corder_[c] = c;
      for (std::int32_t x = 1; x < k_count; ++x) {  // insertion sort, size descending
        const std::int32_t c = corder_[x];
        const std::int32_t size = cstart_[c + 1] - cstart_[c];
        std::int32_t y = x;
        while (y > 0 && cstart_[corder_[y - 1] + 1] - cstart_[corder_[y - 1]] < size) {
          corder_[y] = corder_[y - 1];
          --y;
        }
        corder_[y] = c;
      }
      sort_other(o);
      for (std::int32_t x = 0; x < k_count; ++x)
        vote_component(s, corder_[x], ambiguous_components, inconsistent_components);
    }
    // Unique-candidate rule for what is left without a topology decision.
    for (std::int32_t a = 0; a < n_[s]; ++a) {
      if (reason_[s][a] != unmatched_reason::ambiguous_epipolar || candidates_of(s, a) != 1) continue;
      const std::int32_t k = list_[s][start_[s][a]];
      const std::int32_t b = cand_[o][k];
      if (taken_[b]) {
        reason_[s][a] = unmatched_reason::partner_taken;
        continue;
      }
      take(s, a, b, k);
    }
  }

  void take(int s, std::int32_t a, std::int32_t b, std::int32_t k) noexcept {
    taken_[b] = 1;
    partner_[s][a] = b;
    pair_of_[s][a] = k;
    reason_[s][a] = unmatched_reason::matched;
  }

  void vote_component(int s, std::int32_t c, std::uint32_t& ambiguous_components,
                      std::uint32_t& inconsistent_components) noexcept {
    const int o = 1 - s;
    const match_input& A = in_[s];
    const match_input& B = in_[o];
    const std::int32_t first = cstart_[c], last = cstart_[c + 1];
    // A component of A meets each component of B at one offset only: the components already
    // given an offset in an earlier round take no more votes.
    std::int32_t used[4];
    int used_count = 0;
    for (int round = 0; round < 4; ++round) {
      int h_count = 0;
      for (std::int32_t x = first; x < last; ++x) {
        const std::int32_t a = members_[x];
        if (reason_[s][a] != unmatched_reason::ambiguous_epipolar &&
            reason_[s][a] != unmatched_reason::no_partner_at_offset && reason_[s][a] != unmatched_reason::partner_taken)
          continue;
        for (std::int32_t y = start_[s][a]; y < start_[s][a + 1]; ++y) {
          const std::int32_t k = list_[s][y];
          const std::int32_t b = cand_[o][k];
          if (taken_[b] || B.component[b] < 0) continue;
          bool used_before = false;
          for (int u = 0; u < used_count; ++u) used_before = used_before || used[u] == B.component[b];
          if (used_before) continue;
          const std::int32_t di = B.nodes[b].i - A.nodes[a].i, dj = B.nodes[b].j - A.nodes[a].j;
          int h = 0;
          while (h < h_count && !(hyp_[h].di == di && hyp_[h].dj == dj && hyp_[h].component == B.component[b])) ++h;
          if (h == h_count) {
            if (h_count == max_hypotheses) {
              ++stats_.hypothesis_overflow;
              continue;
            }
            hyp_[h_count++] = hypothesis{di, dj, B.component[b], 0, 0.0};
          }
          ++hyp_[h].votes;
          hyp_[h].sum_sq += static_cast<double>(cand_res_[k]) * cand_res_[k];
        }
      }
      int best = -1;
      for (int h = 0; h < h_count; ++h)
        if (best < 0 || hyp_[h].votes > hyp_[best].votes) best = h;
      if (best < 0 || hyp_[best].votes < cfg_.min_votes) return;
      // Among the competitors, the lowest RMS residual, and the next.
      int first_h = -1, second_h = -1;
      auto rms = [&](int h) { return std::sqrt(hyp_[h].sum_sq / hyp_[h].votes); };
      for (int h = 0; h < h_count; ++h) {
        if (hyp_[h].votes < cfg_.vote_margin * hyp_[best].votes) continue;
        if (first_h < 0 || rms(h) < rms(first_h)) {
          second_h = first_h;
          first_h = h;
        } else if (second_h < 0 || rms(h) < rms(second_h)) {
          second_h = h;
        }
      }
      if (second_h >= 0) {
        const double floor = rms(first_h) > cfg_.residual_floor_px ? rms(first_h) : cfg_.residual_floor_px;
        if (rms(second_h) < cfg_.ambiguity_ratio * floor) {
          ++ambiguous_components;
          for (std::int32_t x = first; x < last; ++x) {
            const std::int32_t a = members_[x];
            if (reason_[s][a] == unmatched_reason::ambiguous_epipolar ||
                reason_[s][a] == unmatched_reason::no_partner_at_offset || reason_[s][a] == unmatched_reason::partner_taken)
              reason_[s][a] = unmatched_reason::ambiguous_offset;
          }
          return;
        }
      }
      const hypothesis chosen = hyp_[first_h];
      used[used_count++] = chosen.component;
      std::int32_t assigned = 0, contradictions = 0;
      for (std::int32_t x = first; x < last; ++x) {
        const std::int32_t a = members_[x];
        if (reason_[s][a] != unmatched_reason::ambiguous_epipolar &&
            reason_[s][a] != unmatched_reason::no_partner_at_offset && reason_[s][a] != unmatched_reason::partner_taken)
          continue;
        bool found = false, was_taken = false;
        for (std::int32_t y = start_[s][a]; y < start_[s][a + 1] && !found; ++y) {
          const std::int32_t k = list_[s][y];
          const std::int32_t b = cand_[o][k];
          if (B.component[b] != chosen.component || B.nodes[b].i - A.nodes[a].i != chosen.di ||
              B.nodes[b].j - A.nodes[a].j != chosen.dj)
            continue;
          if (taken_[b]) {
            was_taken = true;
            continue;
          }
          take(s, a, b, k);
          found = true;
          ++assigned;
        }
        if (!found) {
          reason_[s][a] = was_taken ? unmatched_reason::partner_taken : unmatched_reason::no_partner_at_offset;
          if (!was_taken && other_has(o, chosen.component, A.nodes[a].i + chosen.di, A.nodes[a].j + chosen.dj))
            ++contradictions;
        }
      }
      // The offset is one constant only where the topology of both images is right; a link
      // across a depth discontinuity that happens to look regular breaks that. The symptom: the
      // other image has a crossing where the offset puts the partner, but it is not a candidate
      // (off the epipolar line or out of the depth range). Such a component is not trusted:
      // its pairs could be one column off.
      if (contradictions >= 2 && contradictions > cfg_.max_contradiction_fraction * assigned) {
        ++inconsistent_components;
        for (std::int32_t x = first; x < last; ++x) {
          const std::int32_t a = members_[x];
          if (reason_[s][a] == unmatched_reason::matched) {
            taken_[partner_[s][a]] = 0;
            partner_[s][a] = -1;
            pair_of_[s][a] = -1;
          }
          if (reason_[s][a] == unmatched_reason::matched || reason_[s][a] == unmatched_reason::ambiguous_epipolar ||
              reason_[s][a] == unmatched_reason::no_partner_at_offset || reason_[s][a] == unmatched_reason::partner_taken)
            reason_[s][a] = unmatched_reason::inconsistent_component;
        }
        return;
      }
      if (assigned == 0) return;
    }
  }

  match_input in_[2]{};
  std::int32_t n_[2] = {0, 0};
  match_config cfg_{};
  match_stats stats_{};
  std::size_t count_ = 0;
  stereo_match matches_[Capacity];
  std::int32_t partner_[2][Capacity];
  std::int32_t pair_of_[2][Capacity];
  unmatched_reason reason_[2][Capacity];
  std::int32_t start_[2][Capacity + 1];
  std::int32_t fill_[Capacity + 1];
  std::int32_t cstart_[Capacity + 1];
  std::int32_t members_[Capacity];
  std::int32_t corder_[Capacity];
  std::uint8_t taken_[Capacity];
  std::int32_t cand_[2][MaxCandidates];
  std::int32_t list_[2][MaxCandidates];
  float cand_res_[MaxCandidates];
  float cand_depth_[MaxCandidates];
  hypothesis hyp_[max_hypotheses];
  std::int32_t sorted_[Capacity];
  std::int32_t sorted_count_ = 0;
};

}  // namespace stereo
}  // namespace ridgeline

#endif  // RIDGELINE_STEREO_EPIPOLAR_MATCH_HPP
