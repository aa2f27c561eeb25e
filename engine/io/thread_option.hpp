#pragma once
// A GDAL configuration option set for this thread for the length of a scope, and put back as
// it was after: CPL's thread-local options leave the host's own settings and other threads'
// runs alone.
#include <string>

#include <cpl_conv.h>

namespace urbandict::io {

class thread_option {
public:
  thread_option(const char* key, const char* value) : m_key(key), m_previous(CPLGetThreadLocalConfigOption(key, "")) {
    CPLSetThreadLocalConfigOption(key, value);
  }
  ~thread_option() { CPLSetThreadLocalConfigOption(m_key.c_str(), m_previous.empty() ? nullptr : m_previous.c_str()); }
  thread_option(const thread_option&) = delete;
  thread_option& operator=(const thread_option&) = delete;

private:
  std::string m_key, m_previous;
};

}  // namespace urbandict::io
