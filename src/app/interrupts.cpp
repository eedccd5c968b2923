#include "app/interrupts.h"

#include <pthread.h>
#include <signal.h>

#include <string>
#include <thread>

#include "io/image_io.h"

namespace lr {

namespace {

std::atomic<bool> g_listening{false};
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};

sigset_t interrupt_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

void watch(sigset_t set) {
  for (;;) {
    int signal_number = 0;
    if (sigwait(&set, &signal_number) != 0) continue;
    const bool first = g_signal.exchange(signal_number) == 0;
    if (first && g_listening.load()) {
      g_stop.store(true);
      continue;
    }
    exit_removing_temporaries(128 + signal_number);
  }
}

}  // namespace

void start_watching_interrupts() {
  const sigset_t set = interrupt_signals();
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread(watch, set).detach();
}

Interrupted::Interrupted(int s) : std::runtime_error("interrupted by signal " + std::to_string(s)), signal_number(s) {}

InterruptListener::InterruptListener() { g_listening.store(true); }
InterruptListener::~InterruptListener() { g_listening.store(false); }
const std::atomic<bool>& InterruptListener::stop() const { return g_stop; }
int InterruptListener::signal_number() const { return g_signal.load(); }

}  // namespace lr
