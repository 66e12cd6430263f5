#pragma once
/// \file concurrent_disjoint_sets.h
/// Union-find that threads may call at once (compare-and-swap linking, path halving).
/// A root is always linked under the smaller root, so once the unions are done every set's
/// root is its smallest element, whatever the threads' interleaving: the partition and its
/// roots do not depend on the number of threads.
#include <atomic>
#include <cstddef>
#include <memory>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace myomesh {

class ConcurrentDisjointSets {
public:
    explicit ConcurrentDisjointSets(std::size_t n) : parent_(new std::atomic<int>[n]), size_(n)
    {
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 16), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t i = r.begin(); i != r.end(); ++i) parent_[i].store(int(i), std::memory_order_relaxed);
        });
    }

    std::size_t size() const { return size_; }

    /// The root of \p x's set (its smallest element once no union is running).
    int find(int x) const
    {
        for (;;) {
            int p = parent_[std::size_t(x)].load(std::memory_order_acquire);
            if (p == x) return x;
            const int grandparent = parent_[std::size_t(p)].load(std::memory_order_acquire);
            // Halving: x skips to its grandparent (an ancestor either way, so a lost race is harmless).
            if (grandparent != p) parent_[std::size_t(x)].compare_exchange_weak(p, grandparent, std::memory_order_acq_rel);
            x = grandparent;
        }
    }

    void unite(int a, int b)
    {
        for (;;) {
            a = find(a);
            b = find(b);
            if (a == b) return;
            if (a < b) std::swap(a, b);
            int expected = a; // a is still a root unless another thread linked it meanwhile
            if (parent_[std::size_t(a)].compare_exchange_strong(expected, b, std::memory_order_acq_rel)) return;
        }
    }

private:
    std::unique_ptr<std::atomic<int>[]> parent_;
    std::size_t size_;
};

} // namespace myomesh
