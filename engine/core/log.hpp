#pragma once
// Warnings and notices for the host as they happen (the C ABI's log callback), failed runs
// included. The sink belongs to the thread that runs: a message raised on a worker thread
// reaches no sink, so the host's callback is only ever called on the thread that called ud_run.
#include <string>

namespace urbandict::log {

enum class level : int { warning = 1, notice = 2 };  // the values of UD_LOG_WARNING, UD_LOG_NOTICE

using sink_fn = void (*)(int level, const char* message, void* user_data);

// Calls this thread's sink, if any, with the message (made UTF-8). Never throws.
void emit(level l, const std::string& message) noexcept;

// Adds a warning to a run's list (the report's "warnings") and tells the host's log now.
template <class List>
void warn(List& warnings, const std::string& text) {
  emit(level::warning, text);
  warnings.push_back(text);
}

// Installs a sink on this thread for its lifetime (nullptr: none), and restores the previous.
class scoped_sink {
public:
  scoped_sink(sink_fn fn, void* user_data) noexcept;
  ~scoped_sink();
  scoped_sink(const scoped_sink&) = delete;
  scoped_sink& operator=(const scoped_sink&) = delete;

private:
  sink_fn m_previous_fn;
  void* m_previous_data;
};

}  // namespace urbandict::log
