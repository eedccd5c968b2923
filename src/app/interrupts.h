// SIGINT and SIGTERM (docs/distributed.md). A handler passes each signal to a watcher thread
// (through a pipe, the one async-signal-safe step), which acts on it:
//  - the first signal while a render listens (InterruptListener) asks it to stop: the render
//    stops between tile passes, writes what it has (the image marked interrupted, or its
//    checkpoint) and main exits with 128 + the signal (130 for SIGINT, 143 for SIGTERM);
//  - a second signal, or the first when nothing listens, removes the temporary files and
//    exits at once with 128 + the signal.
#pragma once
#include <atomic>
#include <stdexcept>

namespace lr {

// Installs the handlers and starts the watcher thread. Call once, first thing in main().
void start_watching_interrupts();

// Thrown after an interrupted render has written what it had; main returns 128 + signal.
struct Interrupted : std::runtime_error {
  explicit Interrupted(int signal_number);
  int signal_number;
};

// The signal that asked a listening render to stop, or 0 (it stays set after the listener).
int interrupt_signal();

// While one exists, the first signal sets stop() instead of ending the process. Only what
// has work to save listens (a render, and the writes of what it rendered): a signal while
// the scene loads, the pupil tables are built or a later output blocks ends the process at
// once (issue 25).
class InterruptListener {
 public:
  InterruptListener();
  ~InterruptListener();
  InterruptListener(const InterruptListener&) = delete;
  InterruptListener& operator=(const InterruptListener&) = delete;
  const std::atomic<bool>& stop() const;
  int signal_number() const;  // 0 until a signal came
};

}  // namespace lr
