#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace lr {

std::string format_duration(double seconds) {
  char buf[32];
  if (seconds < 60)
    std::snprintf(buf, sizeof buf, "%.1fs", seconds);
  else if (seconds < 3600)
    std::snprintf(buf, sizeof buf, "%dm%02ds", int(seconds) / 60, int(seconds) % 60);
  else
    std::snprintf(buf, sizeof buf, "%dh%02dm", int(seconds) / 3600, (int(seconds) / 60) % 60);
  return buf;
}

bool ProgressBar::stderr_is_terminal() { return isatty(STDERR_FILENO) == 1; }

ProgressBar::ProgressBar(std::string label, uint64_t total_work, bool quiet)
    : m_label(std::move(label)),
      m_total(total_work == 0 ? 1 : total_work),
      m_enabled(!quiet && stderr_is_terminal()),
      m_start(std::chrono::steady_clock::now()) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::advance(uint64_t work) {
  const uint64_t done = m_done.fetch_add(work, std::memory_order_relaxed) + work;
  if (!m_enabled) return;
  const auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - m_start).count();
  int64_t last = m_last_draw_ms.load(std::memory_order_relaxed);
  if (now_ms - last < 100 && done < m_total) return;
  if (!m_last_draw_ms.compare_exchange_strong(last, now_ms)) return;
  std::unique_lock lock(m_draw_mutex, std::try_to_lock);
  if (lock.owns_lock()) draw(done);
}

void ProgressBar::draw(uint64_t done) {
  const double fraction = double(std::min(done, m_total)) / double(m_total);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
  constexpr int width = 40;
  const int filled = int(fraction * width);
  std::string bar(size_t(filled), '=');
  if (filled < width) bar += '>';
  bar.resize(width, ' ');
  std::string eta = fraction > 0.001 ? format_duration(elapsed * (1.0 - fraction) / fraction) : "?";
  std::fprintf(stderr, "\r%s [%s] %5.1f%%  %s elapsed, ETA %s   ", m_label.c_str(), bar.c_str(), 100.0 * fraction,
               format_duration(elapsed).c_str(), eta.c_str());
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (m_finished) return;
  m_finished = true;
  if (!m_enabled) return;
  std::lock_guard lock(m_draw_mutex);
  std::fprintf(stderr, "\r\033[2K");
  std::fflush(stderr);
}

}  // namespace lr
