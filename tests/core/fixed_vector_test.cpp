#include <doctest/doctest.h>

#include "ridgeline/core/fixed_vector.hpp"

using ridgeline::fixed_vector;

TEST_CASE("fixed_vector: try_push_back fills to capacity, then counts overflow") {
  fixed_vector<int, 3> v;
  CHECK(v.capacity() == 3);
  for (int i = 0; i < 3; ++i) CHECK(v.try_push_back(i * 10) != nullptr);
  CHECK(v.full());
  CHECK(v.try_push_back(99) == nullptr);
  CHECK(v.try_push_back(98) == nullptr);
  CHECK(v.size() == 3);
  CHECK(v.overflow_count() == 2);
  CHECK(v[2] == 20);
  v.clear();
  CHECK(v.empty());
  CHECK(v.overflow_count() == 0);
}

TEST_CASE("fixed_vector: copies own their storage") {
  fixed_vector<int, 4> a;
  a.unchecked_push_back(1);
  a.unchecked_push_back(2);
  fixed_vector<int, 4> b = a;
  b[0] = 7;
  CHECK(a[0] == 1);
  CHECK(b[0] == 7);
  CHECK(b.size() == 2);
  CHECK(b.data() != a.data());
}

TEST_CASE("vector_ref: works over a caller's buffer") {
  int storage[2];
  ridgeline::vector_ref<int> v(storage, 2);
  CHECK(v.try_push_back(5) == &storage[0]);
  CHECK(v.try_push_back(6) == &storage[1]);
  CHECK(v.try_push_back(7) == nullptr);
  CHECK(v.overflow_count() == 1);
}
