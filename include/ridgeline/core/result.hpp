// ridgeline: an expected-like result type for functions that return a value or a status.
#ifndef RIDGELINE_CORE_RESULT_HPP
#define RIDGELINE_CORE_RESULT_HPP

#include <new>
#include <type_traits>
#include <utility>

#include "ridgeline/config.hpp"
#include "ridgeline/core/status.hpp"

namespace ridgeline {

/// Either a T or a non-ok status. Reading value() of a failed result is a programmer error
/// (asserted). T must be nothrow move constructible, so the type works without exceptions.
template <typename T>
class [[nodiscard]] result {
  static_assert(std::is_nothrow_move_constructible<T>::value,
                "result<T> needs a T that is nothrow move constructible, so that it works with "
                "-fno-exceptions; wrap the type or give it a noexcept move constructor.");

 public:
  result(const T& v) noexcept(std::is_nothrow_copy_constructible<T>::value) : ok_(true) {  // NOLINT
    ::new (static_cast<void*>(&storage_)) T(v);
  }
  result(T&& v) noexcept : ok_(true) { ::new (static_cast<void*>(&storage_)) T(std::move(v)); }  // NOLINT
  result(status s) noexcept : ok_(false), status_(s) { RIDGELINE_ASSERT(s != status::ok); }  // NOLINT
  result(const result& o) noexcept(std::is_nothrow_copy_constructible<T>::value)
      : ok_(o.ok_), status_(o.status_) {
    if (ok_) ::new (static_cast<void*>(&storage_)) T(*o.ptr());
  }
  result(result&& o) noexcept : ok_(o.ok_), status_(o.status_) {
    if (ok_) ::new (static_cast<void*>(&storage_)) T(std::move(*o.ptr()));
  }
  result& operator=(const result& o) {
    if (this != &o) { this->~result(); ::new (static_cast<void*>(this)) result(o); }
    return *this;
  }
  result& operator=(result&& o) noexcept {
    if (this != &o) { this->~result(); ::new (static_cast<void*>(this)) result(std::move(o)); }
    return *this;
  }
  ~result() { if (ok_) ptr()->~T(); }

  constexpr bool has_value() const noexcept { return ok_; }
  constexpr explicit operator bool() const noexcept { return ok_; }
  /// status::ok when a value is held, otherwise the failure.
  constexpr status error() const noexcept { return ok_ ? status::ok : status_; }

  T& value() & noexcept { RIDGELINE_ASSERT(ok_); return *ptr(); }
  const T& value() const& noexcept { RIDGELINE_ASSERT(ok_); return *ptr(); }
  T&& value() && noexcept { RIDGELINE_ASSERT(ok_); return std::move(*ptr()); }
  T* operator->() noexcept { return &value(); }
  const T* operator->() const noexcept { return &value(); }
  T& operator*() & noexcept { return value(); }
  const T& operator*() const& noexcept { return value(); }
  T value_or(T fallback) const noexcept { return ok_ ? *ptr() : fallback; }

 private:
  T* ptr() noexcept { return std::launder(reinterpret_cast<T*>(&storage_)); }
  const T* ptr() const noexcept { return std::launder(reinterpret_cast<const T*>(&storage_)); }

  alignas(T) unsigned char storage_[sizeof(T)];
  bool ok_;
  status status_ = status::ok;
};

}  // namespace ridgeline

#endif  // RIDGELINE_CORE_RESULT_HPP
