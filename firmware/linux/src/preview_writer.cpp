// ridgeline-head: preview_writer.hpp.
#include "preview_writer.hpp"

#include <cstdio>
#include <filesystem>
#include <system_error>
#include <utility>

namespace ridgeline::head {

preview_writer::preview_writer(std::string dir) : dir_(std::move(dir)) {
  thread_ = std::thread([this] { run(); });
}

preview_writer::~preview_writer() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  if (failed_ > 0 || dropped_ > 0)
    std::fprintf(stderr, "ridgeline-head: previews: %llu written, %llu failed, %llu dropped (two scans already waiting)\n",
                 static_cast<unsigned long long>(written_.load()), static_cast<unsigned long long>(failed_.load()),
                 static_cast<unsigned long long>(dropped_.load()));
}

void preview_writer::drain() {
  std::unique_lock<std::mutex> lock(mutex_);
  idle_.wait(lock, [this] { return !pending_ready_ && !busy_; });
}

void preview_writer::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] { return pending_ready_ || stop_; });
    if (!pending_ready_) break;  // stopping, nothing waits
    std::swap(pending_, working_);
    pending_ready_ = false;
    busy_ = true;
    lock.unlock();
    write(working_);
    lock.lock();
    busy_ = false;
    idle_.notify_all();
  }
  idle_.notify_all();
}

void preview_writer::write(job& j) {
  const std::string path = dir_ + "/scan_" + std::to_string(j.scan_id) + ".png";
  std::string err;
  // The labels from the runs (io::region_labels_of on the copies).
  labels_.assign(j.cells.size(), 0);
  for (const pixel_run& r : j.runs) {
    if (r.blob < 0 || static_cast<std::size_t>(r.blob) >= j.region_of_blob.size() || r.row < 0 || r.row >= j.height) continue;
    const std::int32_t l = j.region_of_blob[static_cast<std::size_t>(r.blob)];
    for (std::int32_t x = r.x_first < 0 ? 0 : r.x_first; l != 0 && x <= r.x_last && x < j.width; ++x)
      labels_[static_cast<std::size_t>(r.row) * static_cast<std::size_t>(j.width) + static_cast<std::size_t>(x)] = l;
  }
  const result<depth_map> map = depth_map::create(j.cells.data(), j.width, j.height, j.width, j.dx, j.dy, 0, 0);
  if (!map) {
    err = "the map's geometry is invalid";
  } else {
    double total = 0.0;
    for (const io::preview_region& r : j.regions) total += r.volume_mm3;
    char title[160];
    int n = std::snprintf(title, sizeof title, "scan %u  %zu region%s  %.2f mm3", j.scan_id, j.regions.size(),
                          j.regions.size() == 1 ? "" : "s", total);
    if (j.true_mm3 >= 0.0 && n > 0 && static_cast<std::size_t>(n) < sizeof title)
      std::snprintf(title + n, sizeof title - static_cast<std::size_t>(n), "  true %.2f mm3", j.true_mm3);
    io::height_preview_options opt;
    opt.title = title;
    io::height_preview pic;
    io::outcome o = io::render_height_preview(*map, labels_.data(), j.regions.data(), j.regions.size(), opt, pic);
    if (o.ok()) {
      std::error_code ec;
      std::filesystem::create_directories(dir_, ec);
      if (ec)
        o = io::outcome::failure(status::io_error, dir_ + ": cannot create the directory: " + ec.message());
      else
        o = io::write_preview_png_file(path, pic);
    }
    if (!o.ok()) err = o.error;
  }
  if (err.empty()) {
    ++written_;
    return;
  }
  ++failed_;
  std::fprintf(stderr, "ridgeline-head: preview of scan %u not written: %s (%llu failed so far)\n", j.scan_id,
               err.c_str(), static_cast<unsigned long long>(failed_.load()));
}

}  // namespace ridgeline::head
