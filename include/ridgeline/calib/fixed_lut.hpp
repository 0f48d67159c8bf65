// ridgeline: integer-only stripe -> world mapping for microcontrollers: a coarse grid of world
// X and Z (micrometres) over the image, bilinear interpolation in integers. Built on a host
// from a sensor_calibration (calib/mapping.hpp: build_fixed_lut); evaluated here without
// floating point or Eigen. The grid spacing and its measured error are in mapping.hpp.
#ifndef RIDGELINE_CALIB_FIXED_LUT_HPP
#define RIDGELINE_CALIB_FIXED_LUT_HPP

#include <cstddef>
#include <cstdint>
#include <limits>

#include "ridgeline/calib/blob_format.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {
namespace calib {

/// A view of a grid table in caller storage: nodes at u = i << cell_shift, v = j << cell_shift
/// (px), i < nodes_u, j < nodes_v, enough to cover the image; each node holds (X, Z) in um, row
/// by row: nodes[2 * (j * nodes_u + i) + 0] = X, [+ 1] = Z. A node whose pixel does not map to
/// the laser plane in front of the camera holds `invalid_node`.
struct fixed_lut {
  static constexpr std::int32_t invalid_node = std::numeric_limits<std::int32_t>::min();
  static constexpr int max_cell_shift = 7;  ///< cells of up to 128 px

  std::int32_t width_px = 0;
  std::int32_t height_px = 0;
  std::int32_t cell_shift = 4;
  std::int32_t nodes_u = 0;
  std::int32_t nodes_v = 0;
  const std::int32_t* nodes = nullptr;

  /// Nodes along an image axis of `size_px` pixels for cells of 2^shift px.
  static constexpr std::int32_t nodes_for(std::int32_t size_px, std::int32_t shift) noexcept {
    return ((size_px - 1) >> shift) + 2;
  }
  /// int32 values a table for a width x height image needs (2 per node).
  static constexpr std::size_t values_for(std::int32_t width_px, std::int32_t height_px, std::int32_t shift) noexcept {
    return 2u * static_cast<std::size_t>(nodes_for(width_px, shift)) * static_cast<std::size_t>(nodes_for(height_px, shift));
  }

  /// World X and Z (um) of the stripe at image column `column` (whole px) and row
  /// `row_q8` (1/256 px). Integer only: two int64 bilinear blends and a rounded shift.
  /// invalid_argument outside the image (column not in [0, width), row not in
  /// [0, (height - 1) * 256]) or for an unset table; not_found where a cell corner is invalid.
  status evaluate(std::int32_t column, std::int32_t row_q8, std::int32_t& x_um, std::int32_t& z_um) const noexcept {
    if (nodes == nullptr || column < 0 || column >= width_px || row_q8 < 0 ||
        row_q8 > (height_px - 1) * 256)
      return status::invalid_argument;
    const std::int32_t s = cell_shift;
    const std::int32_t iu = column >> s;
    const std::int64_t fu = column - (iu << s);
    const std::int32_t iv = row_q8 >> (s + 8);
    const std::int64_t fv = row_q8 - (iv << (s + 8));
    const std::int64_t su = std::int64_t{1} << s, sv = std::int64_t{1} << (s + 8);
    const std::int32_t* n00 = nodes + 2 * (static_cast<std::ptrdiff_t>(iv) * nodes_u + iu);
    const std::int32_t* n10 = n00 + 2;
    const std::int32_t* n01 = n00 + 2 * nodes_u;
    const std::int32_t* n11 = n01 + 2;
    std::int32_t out[2];
    for (int k = 0; k < 2; ++k) {
      if (n00[k] == invalid_node || n10[k] == invalid_node || n01[k] == invalid_node || n11[k] == invalid_node)
        return status::not_found;
      const std::int64_t top = n00[k] * (su - fu) + n10[k] * fu;
      const std::int64_t bottom = n01[k] * (su - fu) + n11[k] * fu;
      out[k] = static_cast<std::int32_t>(round_shift(top * (sv - fv) + bottom * fv, 2 * s + 8));
    }
    x_um = out[0];
    z_um = out[1];
    return status::ok;
  }

  /// v / 2^k rounded to nearest, halves away from zero, without shifting negative numbers.
  static constexpr std::int64_t round_shift(std::int64_t v, std::int32_t k) noexcept {
    const std::int64_t half = std::int64_t{1} << (k - 1);
    return v >= 0 ? (v + half) >> k : -((-v + half) >> k);
  }
};

/// Payload of a fixed_lut blob: width, height, cell_shift, nodes_u, nodes_v (int32 each), then
/// the nodes.
inline constexpr std::size_t fixed_lut_blob_size(const fixed_lut& t) noexcept {
  return blob_header_bytes + 20u + 4u * 2u * static_cast<std::size_t>(t.nodes_u) * static_cast<std::size_t>(t.nodes_v) +
         blob_crc_bytes;
}

/// Writes the table as a blob into out[0, capacity). too_large (buffer_too_small) when it does
/// not fit, invalid_argument (bad_values) for an unset table.
inline blob_result write_fixed_lut_blob(const fixed_lut& t, std::uint8_t* out, std::size_t capacity) noexcept {
  if (t.nodes == nullptr || t.nodes_u <= 0 || t.nodes_v <= 0) return blob_failure(blob_issue::bad_values);
  const std::size_t values = 2u * static_cast<std::size_t>(t.nodes_u) * static_cast<std::size_t>(t.nodes_v);
  const std::size_t payload = 20u + 4u * values;
  const blob_result r = detail::begin_blob(out, capacity, blob_kind::fixed_lut, payload);
  if (!r.ok()) return r;
  std::uint8_t* p = out + blob_header_bytes;
  detail::put_i32(p + 0, t.width_px);
  detail::put_i32(p + 4, t.height_px);
  detail::put_i32(p + 8, t.cell_shift);
  detail::put_i32(p + 12, t.nodes_u);
  detail::put_i32(p + 16, t.nodes_v);
  for (std::size_t i = 0; i < values; ++i) detail::put_i32(p + 20 + 4 * i, t.nodes[i]);
  detail::finish_blob(out, payload);
  return r;
}

/// Reads a table blob, copying the nodes into storage[0, capacity) (int32 values) and pointing
/// `out.nodes` there. The statuses of blob_issue; too_large (buffer_too_small) when storage is
/// too small; invalid_argument (bad_values) for inconsistent sizes.
inline blob_result read_fixed_lut_blob(const std::uint8_t* in, std::size_t size, std::int32_t* storage,
                                       std::size_t capacity, fixed_lut& out) noexcept {
  std::size_t payload = 0;
  const blob_result r = detail::check_blob(in, size, blob_kind::fixed_lut, 20u, 0x7FFFFFF0u, payload);
  if (!r.ok()) return r;
  const std::uint8_t* p = in + blob_header_bytes;
  fixed_lut t;
  t.width_px = detail::get_i32(p + 0);
  t.height_px = detail::get_i32(p + 4);
  t.cell_shift = detail::get_i32(p + 8);
  t.nodes_u = detail::get_i32(p + 12);
  t.nodes_v = detail::get_i32(p + 16);
  if (t.width_px <= 0 || t.height_px <= 0 || t.cell_shift < 0 || t.cell_shift > fixed_lut::max_cell_shift ||
      t.nodes_u != fixed_lut::nodes_for(t.width_px, t.cell_shift) ||
      t.nodes_v != fixed_lut::nodes_for(t.height_px, t.cell_shift))
    return blob_failure(blob_issue::bad_values);
  const std::size_t values = 2u * static_cast<std::size_t>(t.nodes_u) * static_cast<std::size_t>(t.nodes_v);
  if (payload != 20u + 4u * values) return blob_failure(blob_issue::bad_size);
  if (storage == nullptr || capacity < values) return blob_failure(blob_issue::buffer_too_small);
  for (std::size_t i = 0; i < values; ++i) storage[i] = detail::get_i32(p + 20 + 4 * i);
  t.nodes = storage;
  out = t;
  return r;
}

}  // namespace calib
}  // namespace ridgeline

#endif  // RIDGELINE_CALIB_FIXED_LUT_HPP
