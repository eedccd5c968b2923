// Progress bar with ETA on stderr. Drawn only when stderr is a terminal and not quiet;
// safe to advance from many threads (one of them redraws, at most ~10 times a second).
#pragma once
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace lr {

class ProgressBar {
 public:
  ProgressBar(std::string label, uint64_t total_work, bool quiet);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void advance(uint64_t work = 1);
  // Clears the bar line; called by the destructor too.
  void finish();
  bool enabled() const { return m_enabled; }
  static bool stderr_is_terminal();

 private:
  void draw(uint64_t done);
  std::string m_label;
  uint64_t m_total;
  bool m_enabled;
  bool m_finished = false;
  std::atomic<uint64_t> m_done{0};
  std::atomic<int64_t> m_last_draw_ms{-1000};
  std::mutex m_draw_mutex;
  std::chrono::steady_clock::time_point m_start;
};

// "1h02m", "3m05s", "12.3s"
std::string format_duration(double seconds);

}  // namespace lr
