#pragma once
// A counting global operator new for "no allocation after initialisation" tests: every heap
// allocation in the test binary passes through it. Include in exactly one translation unit per
// test binary (each tests/cpp/test_*.cpp is its own binary). noinline keeps GCC from pairing
// malloc/free across calls and eliding them. g_fill >= 0 fills every new block with that byte, so a
// test can show that a result does not depend on what the heap held before (uninitialised reads).

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <new>

inline std::atomic<long> g_allocations{0};
inline std::atomic<int> g_fill{-1};

__attribute__((noinline)) void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) {
    if (const int f = g_fill.load(std::memory_order_relaxed); f >= 0) std::memset(p, f, n);
    return p;
  }
  throw std::bad_alloc();
}
__attribute__((noinline)) void* operator new[](std::size_t n) { return operator new(n); }
__attribute__((noinline)) void* operator new(std::size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) {
    if (const int f = g_fill.load(std::memory_order_relaxed); f >= 0) std::memset(p, f, n);
    return p;
  }
  throw std::bad_alloc();
}
__attribute__((noinline)) void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
__attribute__((noinline)) void operator delete(void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
__attribute__((noinline)) void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
