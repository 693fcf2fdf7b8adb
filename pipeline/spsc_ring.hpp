#pragma once
// Bounded single-producer/single-consumer ring. Hand-written (not Boost.Lockfree) because
// the stages construct their output in place (reserve/commit, front/pop) so that neither a
// frame nor a detection list is copied, and because the layout is part of the hot path:
// storage allocated once, head and tail on their own cache lines, each side caching the
// other's index so the common case touches no shared line. Producer never blocks: a full
// ring makes try_reserve return nullptr and the caller counts the drop.
#include <atomic>
#include <cstddef>
#include <memory>
#include <type_traits>

namespace uvdar::pipeline {

inline constexpr std::size_t kCacheLine = 64;  // pinned; see docs/architecture.md

template <typename T>
class SpscRing {
  static_assert(std::is_default_constructible_v<T>, "slots are constructed once, up front");

 public:
  explicit SpscRing(std::size_t capacity)
      : capacity_(capacity + 1), slots_(std::make_unique<T[]>(capacity + 1)) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer side.
  [[nodiscard]] T* try_reserve() {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    const std::size_t next = tail + 1 == capacity_ ? 0 : tail + 1;
    if (next == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (next == head_cache_) return nullptr;
    }
    return &slots_[tail];
  }
  void commit() {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    tail_.store(tail + 1 == capacity_ ? 0 : tail + 1, std::memory_order_release);
  }
  [[nodiscard]] bool try_push(const T& v) {
    T* slot = try_reserve();
    if (!slot) return false;
    *slot = v;
    commit();
    return true;
  }

  // Consumer side.
  [[nodiscard]] T* front() {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head == tail_cache_) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head == tail_cache_) return nullptr;
    }
    return &slots_[head];
  }
  void pop() {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    head_.store(head + 1 == capacity_ ? 0 : head + 1, std::memory_order_release);
  }

  [[nodiscard]] bool empty() const {
    return head_.load(std::memory_order_acquire) == tail_.load(std::memory_order_acquire);
  }
  [[nodiscard]] std::size_t capacity() const { return capacity_ - 1; }
  // Either side: the slots committed and not yet popped (a snapshot; the other side moves on).
  [[nodiscard]] std::size_t size() const {
    const std::size_t head = head_.load(std::memory_order_acquire), tail = tail_.load(std::memory_order_acquire);
    return tail >= head ? tail - head : tail + capacity_ - head;
  }

 private:
  const std::size_t capacity_;
  std::unique_ptr<T[]> slots_;
  alignas(kCacheLine) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_ = 0;  // consumer's copy of tail_
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};
  std::size_t head_cache_ = 0;  // producer's copy of head_
  char pad_[kCacheLine - sizeof(std::size_t)] = {};
};

}  // namespace uvdar::pipeline
