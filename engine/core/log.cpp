#include "core/log.hpp"

#include "core/utf8.hpp"

namespace urbandict::log {
namespace {

thread_local sink_fn t_fn = nullptr;
thread_local void* t_user_data = nullptr;

}  // namespace

void emit(level l, const std::string& message) noexcept {
  if (t_fn == nullptr) return;
  try {
    const std::string text = as_utf8(message);
    t_fn(static_cast<int>(l), text.c_str(), t_user_data);
  } catch (...) {
    // A message that cannot be made is not worth failing the run for.
  }
}

scoped_sink::scoped_sink(sink_fn fn, void* user_data) noexcept : m_previous_fn(t_fn), m_previous_data(t_user_data) {
  t_fn = fn;
  t_user_data = user_data;
}

scoped_sink::~scoped_sink() {
  t_fn = m_previous_fn;
  t_user_data = m_previous_data;
}

}  // namespace urbandict::log
