// The core's one way to run work on several threads: a parallel-for over chunks of [0, n), one
// worker object per thread, with an optional progress / cancel hook on the calling thread.
// Threads are started per call (a frame's work dwarfs their start-up); no pool outlives a call.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace cdray {

inline int resolve_threads(int threads) {
    if (threads > 0) return threads;
    const unsigned hw = std::thread::hardware_concurrency();
    return hw ? int(hw) : 1;
}

// Workers for n items in chunks of `chunk`: as many as asked (0: all cores), no more than chunks.
inline int worker_count(int threads, std::size_t n, std::size_t chunk) {
    const std::size_t chunks = (n + std::max<std::size_t>(chunk, 1) - 1) / std::max<std::size_t>(chunk, 1);
    return int(std::max<std::size_t>(1, std::min<std::size_t>(std::size_t(resolve_threads(threads)), chunks)));
}

// Called on the calling thread with (chunks done, chunks total); return false to cancel.
using ProgressFn = std::function<bool(std::size_t, std::size_t)>;

// Runs workers[w](begin, end) over [0, n) in chunks handed out in order, worker w only on its
// own thread. Without `progress` the calling thread is worker 0; with it, the calling thread only
// reports: progress(done, total) about every `interval` seconds and once at the end. A false
// return stops the workers from taking new chunks; so does the first exception, of a worker or of
// progress, which is rethrown once every worker has stopped. Returns false when cancelled.
template <class Worker>
bool run_parallel(std::vector<Worker>& workers, std::size_t n, std::size_t chunk, const ProgressFn& progress = {},
                  double interval = 0.1) {
    chunk = std::max<std::size_t>(chunk, 1);
    const std::size_t chunks = (n + chunk - 1) / chunk;
    std::atomic<std::size_t> next{0}, done{0};
    std::atomic<bool> stop{false};
    std::mutex m;
    std::condition_variable cv;
    std::exception_ptr error;
    auto work = [&](Worker& w) {
        try {
            for (;;) {
                if (stop.load(std::memory_order_relaxed)) break;
                const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
                if (c >= chunks) break;
                w(c * chunk, std::min(n, (c + 1) * chunk));
                if (done.fetch_add(1) + 1 == chunks && progress) {
                    std::lock_guard<std::mutex> lock(m);
                    cv.notify_all();
                }
            }
        } catch (...) {
            std::lock_guard<std::mutex> lock(m);
            if (!error) error = std::current_exception();
            stop = true;
            cv.notify_all();
        }
    };
    // A thread the system refuses to start (its limit of threads or memory) leaves its worker
    // idle: the chunks go to the workers that run, and the answers are the same.
    std::vector<std::thread> pool;
    pool.reserve(workers.size());
    auto start = [&](Worker& w) {
        try {
            pool.emplace_back(work, std::ref(w));
            return true;
        } catch (const std::system_error&) {
            return false;
        }
    };
    bool cancelled = false;
    if (!progress) {
        for (std::size_t i = 1; i < workers.size(); ++i)
            if (!start(workers[i])) break;
        if (!workers.empty()) work(workers[0]);
    } else if (!workers.empty() && !start(workers[0])) {
        work(workers[0]);  // no thread at all: the calling thread works, and reports at the end
        try {
            if (!progress(done.load(), chunks)) cancelled = true;
        } catch (...) {
            if (!error) error = std::current_exception();
        }
    } else {
        for (std::size_t i = 1; i < workers.size(); ++i)
            if (!start(workers[i])) break;
        const auto wait = std::chrono::duration<double>(std::max(0.001, interval));
        for (;;) {
            {
                std::unique_lock<std::mutex> lock(m);
                cv.wait_for(lock, wait, [&] { return done.load() >= chunks || stop.load(); });
            }
            const bool finished = done.load() >= chunks || stop.load();
            try {
                if (!progress(done.load(), chunks)) {
                    cancelled = true;
                    stop = true;
                }
            } catch (...) {
                std::lock_guard<std::mutex> lock(m);
                if (!error) error = std::current_exception();
                stop = true;
            }
            if (finished || stop.load()) break;
        }
    }
    for (auto& t : pool) t.join();
    if (error) std::rethrow_exception(error);
    return !cancelled && done.load() >= chunks;
}

}  // namespace cdray
