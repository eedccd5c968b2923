#include "app/interrupts.h"

#include <signal.h>
#include <unistd.h>

#include <string>
#include <thread>

#include "io/output_file.h"

namespace lr {

namespace {

std::atomic<bool> g_listening{false};
std::atomic<bool> g_stop{false};
std::atomic<int> g_signal{0};
int g_pipe[2] = {-1, -1};

// Any thread may receive the signal (libraries start threads before main): the handler only
// writes the signal number to a pipe (async-signal-safe), the watcher thread does the rest.
void on_signal(int signal_number) {
  const auto byte = static_cast<unsigned char>(signal_number);
  [[maybe_unused]] const ssize_t n = ::write(g_pipe[1], &byte, 1);
}

void watch() {
  for (;;) {
    unsigned char byte = 0;
    if (::read(g_pipe[0], &byte, 1) != 1) continue;
    const int signal_number = byte;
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
  if (::pipe(g_pipe) != 0) return;  // no pipe: the default actions stay
  std::thread(watch).detach();
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int interrupt_signal() { return g_stop.load() ? g_signal.load() : 0; }

Interrupted::Interrupted(int s) : std::runtime_error("interrupted by signal " + std::to_string(s)), signal_number(s) {}

InterruptListener::InterruptListener() { g_listening.store(true); }
InterruptListener::~InterruptListener() { g_listening.store(false); }
const std::atomic<bool>& InterruptListener::stop() const { return g_stop; }
int InterruptListener::signal_number() const { return g_signal.load(); }

}  // namespace lr
