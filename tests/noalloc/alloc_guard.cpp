// ridgeline tests: the replaced global allocation functions behind alloc_guard.hpp.
//
// Linked into the noalloc test executable only: replacing operator new and malloc is a
// whole-program decision, and sanitizers (which intercept malloc themselves) stay out of it.
#include "alloc_guard.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {

std::atomic<int> g_armed{0};
std::atomic<std::size_t> g_allocations{0};
std::atomic<std::size_t> g_deallocations{0};
std::atomic<std::size_t> g_bytes{0};

inline void note_allocation(std::size_t bytes) noexcept {
  if (g_armed.load(std::memory_order_relaxed) > 0) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    g_bytes.fetch_add(bytes, std::memory_order_relaxed);
  }
}

inline void note_deallocation(const void* p) noexcept {
  if (p != nullptr && g_armed.load(std::memory_order_relaxed) > 0) {
    g_deallocations.fetch_add(1, std::memory_order_relaxed);
  }
}

}  // namespace

// --- The C library's allocator, reached without going through the counted entry points. -------

#if defined(__GLIBC__)
// glibc exports its allocator under these names as well, so malloc and friends can be replaced
// by definitions in the executable that forward here (no dlsym bootstrapping needed).
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void __libc_free(void* p);
void* __libc_memalign(std::size_t alignment, std::size_t size);
}

namespace {
inline void* raw_malloc(std::size_t size) noexcept { return __libc_malloc(size); }
inline void* raw_aligned(std::size_t alignment, std::size_t size) noexcept {
  return __libc_memalign(alignment, size);
}
inline void raw_free(void* p) noexcept { __libc_free(p); }
}  // namespace

extern "C" {
void* malloc(std::size_t size) noexcept {
  note_allocation(size);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  note_allocation(count * size);
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  note_allocation(size);
  return __libc_realloc(p, size);
}
void free(void* p) noexcept {
  note_deallocation(p);
  __libc_free(p);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  note_allocation(size);
  return __libc_memalign(alignment, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  note_allocation(size);
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  note_allocation(size);
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return 22;  // EINVAL
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}
#else
// Elsewhere only operator new/delete are replaced; malloc_is_counted() says so.
namespace {
inline void* raw_malloc(std::size_t size) noexcept { return std::malloc(size); }
inline void* raw_aligned(std::size_t alignment, std::size_t size) noexcept {
  return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
}
inline void raw_free(void* p) noexcept { std::free(p); }
}  // namespace
#endif

// --- Global operator new and delete, every replaceable form. ------------------------------------

namespace {

void* counted_new(std::size_t size) noexcept {
  note_allocation(size);
  return raw_malloc(size == 0 ? 1 : size);
}

void* counted_new_aligned(std::size_t size, std::align_val_t alignment) noexcept {
  note_allocation(size);
  return raw_aligned(static_cast<std::size_t>(alignment), size == 0 ? 1 : size);
}

void counted_delete(void* p) noexcept {
  note_deallocation(p);
  raw_free(p);
}

[[noreturn]] void out_of_memory() {
#if defined(__cpp_exceptions)
  throw std::bad_alloc();
#else
  std::abort();
#endif
}

}  // namespace

void* operator new(std::size_t size) {
  void* p = counted_new(size);
  if (p == nullptr) out_of_memory();
  return p;
}
void* operator new[](std::size_t size) {
  void* p = counted_new(size);
  if (p == nullptr) out_of_memory();
  return p;
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return counted_new(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return counted_new(size); }
void* operator new(std::size_t size, std::align_val_t alignment) {
  void* p = counted_new_aligned(size, alignment);
  if (p == nullptr) out_of_memory();
  return p;
}
void* operator new[](std::size_t size, std::align_val_t alignment) {
  void* p = counted_new_aligned(size, alignment);
  if (p == nullptr) out_of_memory();
  return p;
}
void* operator new(std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return counted_new_aligned(size, alignment);
}
void* operator new[](std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return counted_new_aligned(size, alignment);
}

void operator delete(void* p) noexcept { counted_delete(p); }
void operator delete[](void* p) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t) noexcept { counted_delete(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { counted_delete(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { counted_delete(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  counted_delete(p);
}

// --- alloc_guard --------------------------------------------------------------------------------

namespace ridgeline_test {

alloc_stats alloc_totals() noexcept {
  alloc_stats s;
  s.allocations = g_allocations.load(std::memory_order_relaxed);
  s.deallocations = g_deallocations.load(std::memory_order_relaxed);
  s.bytes = g_bytes.load(std::memory_order_relaxed);
  return s;
}

bool malloc_is_counted() noexcept {
#if defined(__GLIBC__)
  return true;
#else
  return false;
#endif
}

alloc_guard::alloc_guard() noexcept : start_(alloc_totals()), armed_(true) {
  g_armed.fetch_add(1, std::memory_order_relaxed);
}

alloc_guard::~alloc_guard() { stop(); }

void alloc_guard::stop() noexcept {
  if (!armed_) return;
  g_armed.fetch_sub(1, std::memory_order_relaxed);
  stop_ = alloc_totals();
  armed_ = false;
}

alloc_stats alloc_guard::counted() const noexcept {
  const alloc_stats end = armed_ ? alloc_totals() : stop_;
  alloc_stats d;
  d.allocations = end.allocations - start_.allocations;
  d.deallocations = end.deallocations - start_.deallocations;
  d.bytes = end.bytes - start_.bytes;
  return d;
}

}  // namespace ridgeline_test
