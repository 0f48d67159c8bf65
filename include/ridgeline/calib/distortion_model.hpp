// ridgeline: which Brown-Conrady terms (calib/types.hpp) a calibration estimates, and the rule
// by which the automatic choice keeps a term.
//
// A term the data cannot see (k3 when the dots reach only r ~ 0.2 in normalised coordinates,
// where r^6 ~ 1e-4) does not help the fit; it only makes the system ill-conditioned and lets the
// terms trade off against each other, which shows in the mapping beyond the observed field.
// `automatic` starts from all five terms and fixes at 0, one at a time and refitting after each,
// the term with the smallest significance |value| / sigma while it is below
// `distortion_selection::min_significance` (or its sigma is undefined: the data do not
// determine it). The radial terms are a series: only the highest one still free (k3, then k2,
// then k1) is a candidate, because k1, k2 and k3 are strongly correlated over a small field
// (-0.9 and beyond), so a lower term can look insignificant only because a higher one has
// taken its part (seen on the default test scene: k2 = -0.01 +- 0.08 beside k3 = 0.86 +- 0.44
// where the truth is 0.12 and 0; fixing k2 first then leaves k3 at 0.8). p1 and p2 are
// candidates each. The report says which terms were fixed and why.
#ifndef RIDGELINE_CALIB_DISTORTION_MODEL_HPP
#define RIDGELINE_CALIB_DISTORTION_MODEL_HPP

#include <cmath>
#include <cstdint>
#include <cstring>

namespace ridgeline {
namespace calib {

/// The distortion terms a calibration estimates; the others are held at 0.
enum class distortion_model : std::uint8_t {
  automatic = 0,  ///< all five, then the undetermined or insignificant ones fixed (default)
  none,           ///< pinhole
  k1,
  k1k2,
  k1k2k3,
  k1k2p1p2,
  full,           ///< k1, k2, k3, p1, p2
};

/// The five terms in the order of camera_intrinsics: bit 0 k1, 1 k2, 2 k3, 3 p1, 4 p2.
namespace distortion_term {
enum : int { k1, k2, k3, p1, p2, count };
}

constexpr const char* distortion_term_name(int term) noexcept {
  switch (term) {
    case distortion_term::k1: return "k1";
    case distortion_term::k2: return "k2";
    case distortion_term::k3: return "k3";
    case distortion_term::p1: return "p1";
    case distortion_term::p2: return "p2";
    default: return "?";
  }
}

/// The terms a model estimates (automatic: all five, before selection).
constexpr std::uint8_t distortion_terms(distortion_model m) noexcept {
  switch (m) {
    case distortion_model::none: return 0x00;
    case distortion_model::k1: return 0x01;
    case distortion_model::k1k2: return 0x03;
    case distortion_model::k1k2k3: return 0x07;
    case distortion_model::k1k2p1p2: return 0x1b;
    case distortion_model::automatic:
    case distortion_model::full: return 0x1f;
  }
  return 0x1f;
}

constexpr const char* to_string(distortion_model m) noexcept {
  switch (m) {
    case distortion_model::automatic: return "auto";
    case distortion_model::none: return "none";
    case distortion_model::k1: return "k1";
    case distortion_model::k1k2: return "k1k2";
    case distortion_model::k1k2k3: return "k1k2k3";
    case distortion_model::k1k2p1p2: return "k1k2p1p2";
    case distortion_model::full: return "full";
  }
  return "?";
}

/// Parses the names of to_string(); false (m unchanged) for any other text.
inline bool distortion_model_from_string(const char* s, distortion_model& m) noexcept {
  if (s == nullptr) return false;
  const distortion_model all[] = {distortion_model::automatic, distortion_model::none, distortion_model::k1,
                                  distortion_model::k1k2, distortion_model::k1k2k3, distortion_model::k1k2p1p2,
                                  distortion_model::full};
  for (const distortion_model c : all)
    if (std::strcmp(s, to_string(c)) == 0) { m = c; return true; }
  return false;
}

/// Why a term has the value it has after a calibration.
enum class distortion_term_state : std::uint8_t {
  estimated = 0,   ///< estimated (and, with automatic, significant)
  not_in_model,    ///< the chosen model leaves it out (held at 0)
  undetermined,    ///< automatic: the data do not determine it (sigma undefined); fixed at 0
  insignificant,   ///< automatic: |value| / sigma below min_significance; fixed at 0
};

constexpr const char* to_string(distortion_term_state s) noexcept {
  switch (s) {
    case distortion_term_state::estimated: return "estimated";
    case distortion_term_state::not_in_model: return "not in the model";
    case distortion_term_state::undetermined: return "not determined by the data";
    case distortion_term_state::insignificant: return "not significant";
  }
  return "?";
}

/// The automatic choice's rule and what it decided.
struct distortion_selection {
  distortion_model model = distortion_model::automatic;
  double min_significance = 3.0;  ///< keep a term while |value| / sigma >= this
  /// Per term: the state, and the significance |value| / sigma measured when it was decided
  /// (NaN where undefined; 0 for terms not in the model).
  distortion_term_state state[distortion_term::count] = {};
  double significance[distortion_term::count] = {};
  int refits = 0;  ///< refinements run again after fixing a term
};

/// One step of the automatic choice: given the free terms' values and sigmas (NaN: undefined),
/// the term to fix next, or -1 when every candidate is significant. Candidates: the highest
/// free radial term, p1 and p2 (see the header comment). `free_terms` as distortion_terms().
inline int least_significant_term(std::uint8_t free_terms, const double (&value)[distortion_term::count],
                                  const double (&sigma)[distortion_term::count], double min_significance,
                                  double& significance) noexcept {
  int worst = -1;
  double worst_t = 0.0;
  int top_radial = -1;
  for (int k = distortion_term::k1; k <= distortion_term::k3; ++k)
    if ((free_terms >> k) & 1u) top_radial = k;
  for (int k = 0; k < distortion_term::count; ++k) {
    if (((free_terms >> k) & 1u) == 0) continue;
    if (k <= distortion_term::k3 && k != top_radial) continue;
    const double t = std::isfinite(sigma[k]) && sigma[k] > 0.0 ? std::fabs(value[k]) / sigma[k]
                                                               : (sigma[k] == 0.0 ? HUGE_VAL : -1.0);
    // -1 marks an undefined sigma: it goes first.
    if (t < min_significance && (worst < 0 || t < worst_t)) { worst = k; worst_t = t; }
  }
  significance = worst_t;
  return worst;
}

/// One round of the automatic choice after a refinement: records each free term's significance
/// |value| / sigma in `sel` (NaN where sigma is undefined); then, for the automatic model, picks
/// the term to fix (least_significant_term), marks it (not significant, or not determined),
/// counts the refit and clears it from `free_terms`. Returns that term, for the caller to set to
/// 0 and refit; -1 when the model is not automatic or every candidate is significant.
inline int select_distortion_step(distortion_selection& sel, std::uint8_t& free_terms,
                                  const double (&value)[distortion_term::count],
                                  const double (&sigma)[distortion_term::count]) noexcept {
  for (int k = 0; k < distortion_term::count; ++k)
    if ((free_terms >> k) & 1u)
      sel.significance[k] = std::isfinite(sigma[k]) && sigma[k] > 0.0 ? std::fabs(value[k]) / sigma[k] : std::nan("");
  if (sel.model != distortion_model::automatic) return -1;
  double t = 0.0;
  const int k = least_significant_term(free_terms, value, sigma, sel.min_significance, t);
  if (k < 0) return -1;
  free_terms = static_cast<std::uint8_t>(free_terms & ~(1u << k));
  sel.state[k] = std::isfinite(sigma[k]) ? distortion_term_state::insignificant : distortion_term_state::undetermined;
  ++sel.refits;
  return k;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_DISTORTION_MODEL_HPP
