// ridgeline host library: sweep_separation.hpp.
#include "ridgeline/host/sweep_separation.hpp"

#include <chrono>
#include <ctime>
#include <memory>
#include <string>

#include "ridgeline/extract/extractor.hpp"

namespace ridgeline::host {

namespace {

template <typename Pixel>
io::outcome separate_impl(const std::vector<rgb_view<Pixel>>& frames, const std::vector<std::int32_t>& numbers,
                          const sweep::keyframe_config& keyframes, const extractor_config& extraction,
                          sweep_separation_result<Pixel>& out) {
  constexpr std::int32_t max_width = 4096;
  using separator = sweep::keyframe_separator<Pixel, sweep_ring_frames, max_width>;
  using extractor = frame_extractor<Pixel, max_width>;
  out = sweep_separation_result<Pixel>{};
  if (frames.size() < 3) return io::outcome::failure(status::invalid_argument, "a sweep needs at least 3 frames");
  if (numbers.size() != frames.size())
    return io::outcome::failure(status::invalid_argument, "one frame number per frame is needed");
  const std::int32_t w = frames[0].width_px(), h = frames[0].height_px();
  const int bits = frames[0].bit_depth();
  for (std::size_t k = 1; k < frames.size(); ++k)
    if (frames[k].width_px() != w || frames[k].height_px() != h || frames[k].bit_depth() != bits)
      return io::outcome::failure(status::invalid_argument,
                                  "frame " + std::to_string(numbers[k]) + " is " + std::to_string(frames[k].width_px()) +
                                      " x " + std::to_string(frames[k].height_px()) + " px at " +
                                      std::to_string(frames[k].bit_depth()) + " bits, frame " +
                                      std::to_string(numbers[0]) + " " + std::to_string(w) + " x " +
                                      std::to_string(h) + " at " + std::to_string(bits));
  if (w < 1 || h < 1 || w > max_width)
    return io::outcome::failure(status::invalid_argument, "frames of " + std::to_string(w) + " px width (1.." +
                                                              std::to_string(max_width) + ")");
  const sweep::separation_sizes sz = separator::sizes_for(w, h);
  std::vector<Pixel> ring(sz.frames), reference(sz.reference), background(sz.background), laser(sz.laser);
  std::vector<sweep::row_span> spans(sz.spans);
  std::vector<std::uint8_t> counts(sz.span_counts);
  std::vector<sweep::row_outcome> rows(sz.rows);
  const sweep::separation_buffers<Pixel> buf{ring.data(),       ring.size(),   reference.data(), reference.size(),
                                             spans.data(),      spans.size(),  counts.data(),    counts.size(),
                                             background.data(), background.size(), laser.data(), laser.size(),
                                             rows.data(),       rows.size()};
  std::unique_ptr<separator> sep(new separator());
  if (sep->configure(keyframes, w, h, bits, buf) != status::ok)
    return io::outcome::failure(status::invalid_argument, "the separation settings or the frame size are not accepted");
  std::unique_ptr<extractor> ex(new extractor());
  extractor_config ec = extraction;
  ec.axis = stripe_axis::rows;
  if (ex->configure(ec) != status::ok)
    return io::outcome::failure(status::invalid_argument, "the extractor settings are not accepted");
  std::vector<stripe_point> points(static_cast<std::size_t>(h));
  sweep::separating_extractor<separator, extractor> chain(*sep, *ex, points.data(), points.size());
  std::vector<std::uint32_t> sum(3 * static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
  status failed = status::ok;
  auto sink = [&](const sweep::separated_frame<Pixel>& f, const stripe_point* pts, std::size_t lines, status s) {
    if (s != status::ok) {
      failed = s;
      return;
    }
    const std::int32_t number = numbers[static_cast<std::size_t>(f.frame)];
    for (std::size_t y = 0; y < lines; ++y)
      if (pts[y].valid())
        out.centres.push_back(laser_centre{number, static_cast<std::int32_t>(y), static_cast<float>(pts[y].x.q8) / 256.0f});
    for (std::int32_t y = 0; y < h; ++y) {
      const Pixel* row = f.background.row_ptr(y);
      std::uint32_t* acc = sum.data() + static_cast<std::size_t>(y) * 3 * static_cast<std::size_t>(w);
      for (std::int32_t x = 0; x < 3 * w; ++x) acc[x] += row[x];
    }
  };
  const std::clock_t t0 = std::clock();  // processor time: one core, whatever else runs
  for (const rgb_view<Pixel>& f : frames) {
    const status s = chain.push(f, sink);
    if (s != status::ok) return io::outcome::failure(s, std::string("separation: ") + to_string(s));
  }
  if (const status s = chain.flush(sink); s != status::ok)
    return io::outcome::failure(s, std::string("separation: ") + to_string(s));
  if (failed != status::ok) return io::outcome::failure(failed, std::string("extraction: ") + to_string(failed));
  out.separate_extract_ms = 1000.0 * static_cast<double>(std::clock() - t0) / CLOCKS_PER_SEC;
  out.per_frame_ms = out.separate_extract_ms / static_cast<double>(frames.size());
  out.counters = sep->counters();
  out.width_px = w;
  out.height_px = h;
  out.background.resize(sum.size());
  const std::uint32_t nf = static_cast<std::uint32_t>(frames.size());
  for (std::size_t i = 0; i < sum.size(); ++i) out.background[i] = static_cast<Pixel>((sum[i] + nf / 2) / nf);
  return io::outcome::success();
}

}  // namespace

io::outcome separate_sweep(const std::vector<rgb_view<std::uint8_t>>& frames, const std::vector<std::int32_t>& numbers,
                           const sweep::keyframe_config& keyframes, const extractor_config& extraction,
                           sweep_separation_result<std::uint8_t>& out) {
  return separate_impl(frames, numbers, keyframes, extraction, out);
}
io::outcome separate_sweep(const std::vector<rgb_view<std::uint16_t>>& frames, const std::vector<std::int32_t>& numbers,
                           const sweep::keyframe_config& keyframes, const extractor_config& extraction,
                           sweep_separation_result<std::uint16_t>& out) {
  return separate_impl(frames, numbers, keyframes, extraction, out);
}

}  // namespace ridgeline::host
