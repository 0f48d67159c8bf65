// ridgeline: fixed-capacity vectors that never allocate and count what did not fit.
//
// Shape after ETL and the inplace_vector proposal: `vector_ref<T>` holds pointer, size and
// capacity and carries every operation, so algorithms take a `vector_ref<T>&` and never see the
// capacity as a template parameter; `fixed_vector<T, N>` only adds in-object storage;
// `vector_ref<T>` over a caller's buffer (DMA memory, a linker section) is the third form.
#ifndef RIDGELINE_CORE_FIXED_VECTOR_HPP
#define RIDGELINE_CORE_FIXED_VECTOR_HPP

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "ridgeline/config.hpp"

namespace ridgeline {

/// A vector over storage it does not own. T must be trivially copyable and default
/// constructible (points, candidates, runs): elements are assigned, never constructed in place.
template <typename T>
class vector_ref {
  static_assert(std::is_trivially_copyable<T>::value && std::is_default_constructible<T>::value,
                "ridgeline's fixed-capacity containers hold plain data: make T trivially copyable "
                "and default constructible.");

 public:
  constexpr vector_ref() noexcept = default;
  /// Views `capacity` elements at `storage` as an empty vector.
  constexpr vector_ref(T* storage, std::size_t capacity) noexcept
      : data_(storage), capacity_(capacity) {}
  /// Views `capacity` elements at `storage` whose first `size` (<= capacity, asserted) are
  /// already in use: a vector resumed over storage kept elsewhere.
  constexpr vector_ref(T* storage, std::size_t capacity, std::size_t size) noexcept
      : data_(storage), size_(size), capacity_(capacity) {
    RIDGELINE_ASSERT(size <= capacity);
  }

  constexpr std::size_t size() const noexcept { return size_; }
  constexpr std::size_t capacity() const noexcept { return capacity_; }
  constexpr bool empty() const noexcept { return size_ == 0; }
  constexpr bool full() const noexcept { return size_ == capacity_; }
  /// How many try_push_back calls failed since the last clear(): data that was lost, counted.
  constexpr std::uint32_t overflow_count() const noexcept { return overflow_; }

  constexpr T* data() noexcept { return data_; }
  constexpr const T* data() const noexcept { return data_; }
  constexpr T* begin() noexcept { return data_; }
  constexpr T* end() noexcept { return data_ + size_; }
  constexpr const T* begin() const noexcept { return data_; }
  constexpr const T* end() const noexcept { return data_ + size_; }

  constexpr T& operator[](std::size_t i) noexcept { return RIDGELINE_ASSERT(i < size_), data_[i]; }
  constexpr const T& operator[](std::size_t i) const noexcept {
    return RIDGELINE_ASSERT(i < size_), data_[i];
  }
  constexpr T& back() noexcept { return RIDGELINE_ASSERT(size_ > 0), data_[size_ - 1]; }
  constexpr const T& back() const noexcept { return RIDGELINE_ASSERT(size_ > 0), data_[size_ - 1]; }

  /// Appends v if there is room and returns a pointer to it; returns nullptr and counts one
  /// overflow when full (the element is dropped, the vector is unchanged).
  constexpr T* try_push_back(const T& v) noexcept {
    if (size_ >= capacity_) {
      ++overflow_;
      return nullptr;
    }
    data_[size_] = v;
    return &data_[size_++];
  }
  /// Appends v; the caller guarantees !full() (asserted).
  constexpr T& unchecked_push_back(const T& v) noexcept {
    RIDGELINE_ASSERT(size_ < capacity_);
    data_[size_] = v;
    return data_[size_++];
  }
  constexpr void pop_back() noexcept { RIDGELINE_ASSERT(size_ > 0); --size_; }
  /// Shrinks to n elements (n <= size(), asserted).
  constexpr void truncate(std::size_t n) noexcept { RIDGELINE_ASSERT(n <= size_); size_ = n; }
  /// Empties the vector and resets the overflow count.
  constexpr void clear() noexcept { size_ = 0; overflow_ = 0; }

 protected:
  constexpr void rebind(T* storage) noexcept { data_ = storage; }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t capacity_ = 0;
  std::uint32_t overflow_ = 0;
};

/// A vector with room for N elements inside the object.
template <typename T, std::size_t N>
class fixed_vector : public vector_ref<T> {
  static_assert(N > 0, "fixed_vector needs a capacity N of at least 1.");

 public:
  constexpr fixed_vector() noexcept : vector_ref<T>(storage_, N) {}
  // Copies re-point the base at their own storage.
  fixed_vector(const fixed_vector& o) noexcept : vector_ref<T>(o) {
    this->rebind(storage_);
    for (std::size_t i = 0; i < o.size(); ++i) storage_[i] = o.storage_[i];
  }
  fixed_vector& operator=(const fixed_vector& o) noexcept {
    if (this != &o) {
      vector_ref<T>::operator=(o);
      this->rebind(storage_);
      for (std::size_t i = 0; i < o.size(); ++i) storage_[i] = o.storage_[i];
    }
    return *this;
  }
  static constexpr std::size_t static_capacity = N;

 private:
  T storage_[N] = {};
};

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_FIXED_VECTOR_HPP
