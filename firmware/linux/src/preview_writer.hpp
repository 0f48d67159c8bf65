// ridgeline-head: the per-scan preview pictures (--preview-dir DIR, io/height_preview.hpp),
// drawn and written on a thread of their own, so that neither the drawing (tens of ms) nor the
// file system ever holds up the acquisition or the analysis. The analysis thread, once a
// scan's analysis ends, hands over a copy of the levelled map, the segmentation's runs and the regions' values (submit: a copy into buffers reused
// from scan to scan); while a picture is still being written, one more scan waits and any
// further one is dropped and counted. A picture that cannot be drawn or written is counted
// and reported on stderr; it never stops the head.
#ifndef RIDGELINE_HEAD_PREVIEW_WRITER_HPP
#define RIDGELINE_HEAD_PREVIEW_WRITER_HPP

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ridgeline/core/run_length_labels.hpp"
#include "ridgeline/depth/depth_map.hpp"
#include "ridgeline/io/height_preview.hpp"
#include "ridgeline/measure/scan_analysis.hpp"

namespace ridgeline::head {

class preview_writer {
 public:
  /// Pictures go to DIR/scan_<scan id>.png (DIR is created when missing, at the first picture).
  explicit preview_writer(std::string dir);
  /// Writes the scan still waiting, then ends the thread; prints the counts when any picture
  /// failed or was dropped.
  ~preview_writer();
  preview_writer(const preview_writer&) = delete;
  preview_writer& operator=(const preview_writer&) = delete;

  /// Hands over one scan: `levelled` (heights above the datum), the segmenter that labelled it
  /// (measure/segment.hpp: its runs and kept regions), `count` measured regions and the title's
  /// numbers (true_mm3 < 0: unknown). Never blocks on the writing; drops the scan (counted)
  /// when two are already in hand.
  template <class Segmenter>
  void submit(const depth_map& levelled, const Segmenter& seg, const scan_region* regions, std::size_t count,
              std::uint32_t scan_id, double true_mm3) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (pending_ready_) {
      ++dropped_;
      return;
    }
    job& j = pending_;
    j.scan_id = scan_id;
    j.true_mm3 = true_mm3;
    j.width = levelled.width_cells();
    j.height = levelled.height_cells();
    j.dx = levelled.dx_um();
    j.dy = levelled.dy_um();
    j.cells.resize(static_cast<std::size_t>(j.width) * static_cast<std::size_t>(j.height));
    for (std::int32_t r = 0; r < j.height; ++r) {
      const std::int32_t* row = levelled.row_ptr(r);
      std::copy(row, row + j.width, j.cells.begin() + static_cast<std::ptrdiff_t>(r) * j.width);
    }
    j.runs.assign(seg.runs(), seg.runs() + seg.run_count());
    j.region_of_blob.assign(seg.labeller().blob_count(), 0);
    for (std::size_t k = 0; k < seg.region_count() && k < count; ++k) {
      const std::int32_t b = seg.region_blob(k);
      if (b >= 0 && static_cast<std::size_t>(b) < j.region_of_blob.size())
        j.region_of_blob[static_cast<std::size_t>(b)] = static_cast<std::int32_t>(k + 1);
    }
    j.regions.resize(count);
    for (std::size_t k = 0; k < count; ++k) j.regions[k] = {regions[k].volume_with_rim_mm3, regions[k].measure.max_height_mm};
    pending_ready_ = true;
    lock.unlock();
    wake_.notify_one();
  }

  std::uint64_t written() const noexcept { return written_.load(); }
  std::uint64_t failed() const noexcept { return failed_.load(); }
  std::uint64_t dropped() const noexcept { return dropped_.load(); }
  /// Waits until every scan handed over is written (or failed).
  void drain();

 private:
  struct job {
    std::uint32_t scan_id = 0;
    double true_mm3 = -1.0;
    std::int32_t width = 0, height = 0, dx = 1, dy = 1;
    std::vector<std::int32_t> cells;
    std::vector<pixel_run> runs;
    std::vector<std::int32_t> region_of_blob;  // the labeller's blob -> k + 1 (0: not kept)
    std::vector<io::preview_region> regions;
  };
  void run();
  void write(job& j);

  std::string dir_;
  std::mutex mutex_;
  std::condition_variable wake_, idle_;
  job pending_, working_;
  bool pending_ready_ = false, busy_ = false, stop_ = false;
  std::vector<std::int32_t> labels_;
  std::atomic<std::uint64_t> written_{0}, failed_{0}, dropped_{0};
  std::thread thread_;
};

}  // namespace ridgeline::head

#endif  // RIDGELINE_HEAD_PREVIEW_WRITER_HPP
