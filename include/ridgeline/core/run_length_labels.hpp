// ridgeline: run-length encoding and 8-connected labelling of a binary image, in fixed tables.
//
// The image (or any grid through label_rows: a depth map, a mask) is thresholded on the fly by
// a caller's integer classifier; foreground pixels are kept as runs (row, first x, last x), runs that touch (8-connectivity: their x ranges overlap
// or meet diagonally on adjacent rows) are merged by union-find on a label table, and every
// blob's area, bounding box and first and second moments are summed from its runs in 64-bit
// integers. Integer arithmetic only; no heap; a full run or label table is reported, never
// overrun.
#ifndef RIDGELINE_CORE_RUN_LENGTH_LABELS_HPP
#define RIDGELINE_CORE_RUN_LENGTH_LABELS_HPP

#include <cstddef>
#include <cstdint>

#include "ridgeline/core/image_view.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {

/// One run of foreground pixels: x_first .. x_last (inclusive) of one row. After labelling,
/// `blob` is the index of its blob (0 .. blob_count() - 1).
struct pixel_run {
  std::int16_t row = 0;
  std::int16_t x_first = 0;
  std::int16_t x_last = 0;
  std::int32_t blob = 0;
};

/// Sums over one 8-connected blob. Pixel coordinates are integers (pixel centres).
struct blob_moments {
  std::int64_t area_px = 0;   ///< pixel count
  std::int64_t sum_x = 0;     ///< sum of x
  std::int64_t sum_y = 0;     ///< sum of y
  std::int64_t sum_xx = 0;    ///< sum of x^2
  std::int64_t sum_yy = 0;    ///< sum of y^2
  std::int64_t sum_xy = 0;    ///< sum of x * y
  std::int32_t x_min = 0, x_max = 0, y_min = 0, y_max = 0;  ///< bounding box, inclusive
  bool touches_border = false;  ///< a pixel lies in the first or last row or column
};

/// The simplest classifier: a global threshold. Foreground is I <= threshold_dn when `below`,
/// else I > threshold_dn.
struct global_threshold {
  std::uint32_t threshold_dn = 0;
  bool below = true;
  constexpr void begin_row(std::int32_t) noexcept {}
  template <typename Pixel>
  constexpr bool operator()(Pixel p, std::int32_t) const noexcept {
    return below ? static_cast<std::uint32_t>(p) <= threshold_dn : static_cast<std::uint32_t>(p) > threshold_dn;
  }
};

/// Which table was too small when labelling failed.
enum class labelling_overflow : std::uint8_t { none = 0, runs, labels };

/// A run-length labeller with room for MaxRuns runs and MaxLabels provisional labels (the
/// number of blobs is at most the number of labels). Images up to 32767 x 32767 pixels.
/// About 12 * MaxRuns + 84 * MaxLabels bytes.
template <std::size_t MaxRuns, std::size_t MaxLabels>
class run_labeller {
  static_assert(MaxRuns >= 1 && MaxLabels >= 1,
                "run_labeller needs room for at least one run and one label.");
  static_assert(MaxLabels <= 0x7fffffff, "run_labeller: MaxLabels must fit a 32-bit label.");

 public:
  static constexpr std::size_t max_runs = MaxRuns;
  static constexpr std::size_t max_labels = MaxLabels;

  /// Labels the foreground pixels of `img`. `classify` is called as classify.begin_row(y) once
  /// per row, then classify(pixel, x) -> bool for pixels of that row in increasing x (a pixel
  /// may be asked twice); true means foreground. Returns
  /// - ok: runs(), blobs() describe the image;
  /// - invalid_argument: the image is empty or larger than 32767 px in either direction;
  /// - buffer_full: more runs than MaxRuns or more provisional labels than MaxLabels
  ///   (overflow() says which); the tables then hold nothing usable (blob_count() is 0).
  template <typename Pixel, typename Classifier>
  status label(image_view<Pixel> img, Classifier& classify) noexcept {
    if (img.empty() || img.data() == nullptr) return reset_and(status::invalid_argument);
    pixel_rows<Pixel, Classifier> rows{img, classify, nullptr};
    return label_rows(img.width_px(), img.height_px(), rows);
  }

  /// Labels a width x height grid that is not an image of pixels (a depth map, a mask). The
  /// classifier is called as classify.begin_row(y) once per row, then classify(x) -> bool for
  /// cells of that row in increasing x (a cell may be asked twice); true means foreground.
  /// Returns ok, invalid_argument (a size <= 0 or > 32767) or buffer_full, as label().
  template <typename RowClassifier>
  status label_rows(std::int32_t width, std::int32_t height, RowClassifier& classify) noexcept {
    run_count_ = 0;
    label_count_ = 0;
    blob_count_ = 0;
    overflow_ = labelling_overflow::none;
    const std::int32_t w = width;
    const std::int32_t h = height;
    if (w <= 0 || h <= 0 || w > 32767 || h > 32767) return status::invalid_argument;
    width_ = w;
    height_ = h;

    std::size_t prev_first = 0;  // runs of the previous row: [prev_first, prev_end)
    std::size_t prev_end = 0;
    for (std::int32_t y = 0; y < h; ++y) {
      classify.begin_row(y);
      const std::size_t row_first = run_count_;
      std::size_t scan = prev_first;  // first previous-row run that may still touch
      std::int32_t x = 0;
      while (x < w) {
        while (x < w && !classify(x)) ++x;
        if (x >= w) break;
        const std::int32_t x0 = x;
        while (x < w && classify(x)) ++x;
        const std::int32_t x1 = x - 1;
        if (run_count_ >= MaxRuns) return fail(labelling_overflow::runs);
        std::int32_t lab = -1;
        // Previous-row runs ending before x0 - 1 cannot touch this run or any later one.
        while (scan < prev_end && runs_[scan].x_last < x0 - 1) ++scan;
        for (std::size_t k = scan; k < prev_end && runs_[k].x_first <= x1 + 1; ++k) {
          const std::int32_t other = runs_[k].blob;  // provisional label
          if (lab < 0) {
            lab = find(other);
          } else {
            lab = unite(lab, other);
          }
        }
        if (lab < 0) {
          if (label_count_ >= MaxLabels) return fail(labelling_overflow::labels);
          lab = static_cast<std::int32_t>(label_count_);
          parent_[label_count_++] = lab;
        }
        pixel_run& r = runs_[run_count_++];
        r.row = static_cast<std::int16_t>(y);
        r.x_first = static_cast<std::int16_t>(x0);
        r.x_last = static_cast<std::int16_t>(x1);
        r.blob = lab;
      }
      prev_first = row_first;
      prev_end = run_count_;
    }

    // Number the roots 0.. in order of first appearance, then sum each run into its blob.
    for (std::size_t l = 0; l < label_count_; ++l) blob_of_[l] = -1;
    for (std::size_t l = 0; l < label_count_; ++l) {
      const std::int32_t root = find(static_cast<std::int32_t>(l));
      if (blob_of_[root] < 0) {
        blob_of_[root] = static_cast<std::int32_t>(blob_count_);
        blobs_[blob_count_++] = blob_moments{0, 0, 0, 0, 0, 0, w, -1, h, -1, false};
      }
    }
    for (std::size_t k = 0; k < run_count_; ++k) {
      pixel_run& r = runs_[k];
      r.blob = blob_of_[find(r.blob)];
      add_run(blobs_[r.blob], r);
    }
    return status::ok;
  }

  /// Which table overflowed in the last label() call (none after success).
  labelling_overflow overflow() const noexcept { return overflow_; }

  std::size_t run_count() const noexcept { return run_count_; }
  /// The runs in row order, and within a row in x order.
  const pixel_run* runs() const noexcept { return runs_; }
  std::size_t blob_count() const noexcept { return blob_count_; }
  const blob_moments& blob(std::size_t i) const noexcept {
    return RIDGELINE_ASSERT(i < blob_count_), blobs_[i];
  }
  /// Index of the first run of row y (or of a later row; run_count() if none), by bisection.
  std::size_t first_run_of_row(std::int32_t y) const noexcept {
    std::size_t lo = 0;
    std::size_t hi = run_count_;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (runs_[mid].row < y) lo = mid + 1; else hi = mid;
    }
    return lo;
  }

 private:
  // Adapts a pixel classifier (pixel, x) to the row interface of label_rows.
  template <typename Pixel, typename Classifier>
  struct pixel_rows {
    image_view<Pixel> img;
    Classifier& inner;
    const Pixel* row;
    void begin_row(std::int32_t y) noexcept {
      row = img.row_ptr(y);
      inner.begin_row(y);
    }
    bool operator()(std::int32_t x) noexcept { return inner(row[x], x); }
  };
  status reset_and(status s) noexcept {
    run_count_ = 0;
    label_count_ = 0;
    blob_count_ = 0;
    overflow_ = labelling_overflow::none;
    return s;
  }
  status fail(labelling_overflow why) noexcept {
    overflow_ = why;
    run_count_ = 0;
    blob_count_ = 0;
    return status::buffer_full;
  }
  std::int32_t find(std::int32_t l) noexcept {
    while (parent_[l] != l) {
      parent_[l] = parent_[parent_[l]];  // path halving
      l = parent_[l];
    }
    return l;
  }
  // Joins two sets; the smaller root survives, so roots keep their order of appearance.
  std::int32_t unite(std::int32_t root_a, std::int32_t other) noexcept {
    const std::int32_t b = find(other);
    if (b == root_a) return root_a;
    if (b < root_a) {
      parent_[root_a] = b;
      return b;
    }
    parent_[b] = root_a;
    return root_a;
  }
  // Adds one run to a blob's sums: sum of x over x0..x1 is n (x0 + x1) / 2 (always an integer),
  // sum of x^2 is S(x1) - S(x0 - 1) with S(k) = k (k + 1) (2k + 1) / 6.
  void add_run(blob_moments& b, const pixel_run& r) const noexcept {
    const std::int64_t x0 = r.x_first;
    const std::int64_t x1 = r.x_last;
    const std::int64_t y = r.row;
    const std::int64_t n = x1 - x0 + 1;
    const std::int64_t sx = n * (x0 + x1) / 2;
    auto s2 = [](std::int64_t k) noexcept { return k * (k + 1) * (2 * k + 1) / 6; };
    b.area_px += n;
    b.sum_x += sx;
    b.sum_y += n * y;
    b.sum_xx += s2(x1) - s2(x0 - 1);
    b.sum_yy += n * y * y;
    b.sum_xy += sx * y;
    if (r.x_first < b.x_min) b.x_min = r.x_first;
    if (r.x_last > b.x_max) b.x_max = r.x_last;
    if (r.row < b.y_min) b.y_min = r.row;
    if (r.row > b.y_max) b.y_max = r.row;
    if (r.x_first == 0 || r.x_last == width_ - 1 || r.row == 0 || r.row == height_ - 1)
      b.touches_border = true;
  }

  pixel_run runs_[MaxRuns] = {};
  std::int32_t parent_[MaxLabels] = {};
  std::int32_t blob_of_[MaxLabels] = {};
  blob_moments blobs_[MaxLabels] = {};
  std::size_t run_count_ = 0;
  std::size_t label_count_ = 0;
  std::size_t blob_count_ = 0;
  std::int32_t width_ = 0;
  std::int32_t height_ = 0;
  labelling_overflow overflow_ = labelling_overflow::none;
};

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_RUN_LENGTH_LABELS_HPP
