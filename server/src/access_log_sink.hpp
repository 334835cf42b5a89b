#pragma once
// An spdlog sink that writes to stderr without flushing every line: the
// access log writes one line per request, and a flush per line is a system
// call per request. main() flushes every second and at exit.
#include <spdlog/sinks/base_sink.h>

#include <cstdio>
#include <mutex>

namespace formation::server {

class buffered_stderr_sink : public spdlog::sinks::base_sink<std::mutex> {
 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    spdlog::memory_buf_t formatted;
    formatter_->format(msg, formatted);
    std::fwrite(formatted.data(), 1, formatted.size(), stderr);
  }
  void flush_() override { std::fflush(stderr); }
};

}  // namespace formation::server
