#pragma once
// Errors the engine raises. The status values are declared in schemas/v1/status.json, which
// scripts/generate_status.py writes here and into plugin/capi/urbandict.h; the engine knows
// nothing else of its hosts.
#include <stdexcept>
#include <string>

namespace urbandict {

enum class status : int {
  // BEGIN GENERATED status codes: scripts/generate_status.py from schemas/v1/status.json
  ok = 0,
  internal = 1,
  misuse = 2,
  no_memory = 3,
  bad_request = 10,
  input_open = 20,
  input_invalid = 21,
  output = 30,
  interrupted = 40,
  // END GENERATED status codes
};

// An error with its status and a message an analyst can act on (naming the file, layer,
// feature or field where there is one).
class error : public std::runtime_error {
public:
  error(status code, const std::string& message) : std::runtime_error(message), m_code(code) {}
  status code() const noexcept { return m_code; }

private:
  status m_code;
};

// Thrown when the progress callback or a cancel request stops the run.
class interrupted : public error {
public:
  interrupted() : error(status::interrupted, "user interrupt: the run was cancelled and left no output") {}
};

}  // namespace urbandict
