// keyless_intent_reader DOMAIN PARTITION: a process with a keyless reader of the intent topic
// (keyless_intent_reader.hpp). Prints "ready PID" once the reader exists, takes what arrives, and
// on SIGTERM prints "taken N" and exits.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "tests/service/keyless/keyless_intent_reader.hpp"

namespace {
volatile sig_atomic_t g_stop = 0;
void on_term(int /*signal*/) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: keyless_intent_reader DOMAIN PARTITION\n");
    return 2;
  }
  signal(SIGTERM, on_term);
  lanecast::testing::KeylessIntentReader reader(std::stoi(argv[1]), argv[2]);
  std::printf("ready %d\n", static_cast<int>(getpid()));
  std::fflush(stdout);
  while (g_stop == 0) {
    reader.take();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));  // a polling client
  }
  std::printf("taken %zu\n", reader.take());
  return 0;
}
