// The C ABI over the engine. Every entry point goes through guarded(), the one place where
// C++ exceptions are caught and turned into a status code and the context's error text.
#include "urbandict.h"

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>
#include <string>

#include <gdal.h>

#include "core/error.hpp"
#include "core/log.hpp"
#include "core/parallel.hpp"
#include "core/progress.hpp"
#include "core/utf8.hpp"
#include "core/version.hpp"
#include "request/request.hpp"
#include "run/run.hpp"

using urbandict::status;

static_assert(UD_OK == static_cast<int>(status::ok));
static_assert(UD_ERROR == static_cast<int>(status::internal));
static_assert(UD_MISUSE == static_cast<int>(status::misuse));
static_assert(UD_NOMEM == static_cast<int>(status::no_memory));
static_assert(UD_BAD_REQUEST == static_cast<int>(status::bad_request));
static_assert(UD_INPUT_OPEN == static_cast<int>(status::input_open));
static_assert(UD_INPUT_INVALID == static_cast<int>(status::input_invalid));
static_assert(UD_OUTPUT == static_cast<int>(status::output));
static_assert(UD_INTERRUPTED == static_cast<int>(status::interrupted));

static_assert(UD_LOG_WARNING == static_cast<int>(urbandict::log::level::warning));
static_assert(UD_LOG_NOTICE == static_cast<int>(urbandict::log::level::notice));

// What the header says a context holds, and nothing else: the GEOS and PROJ contexts and the
// GDAL error handler belong to each run and live on its stack.
struct ud_context {
  std::string message;
  int code = UD_OK;
  // Set by ud_cancel() from any thread; cleared only when a ud_run() returns, so a cancel sent
  // before a run starts cancels that run.
  std::atomic<bool> cancel_requested{false};
  ud_log_fn log_fn = nullptr;
  void* log_user_data = nullptr;
  int threads = 0;  // 0: one per hardware thread
};

namespace {

void register_gdal_drivers() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}

// Every error a user can cause is an urbandict::error with its own status and message; what
// reaches here otherwise (a C++ exception, status::internal) is a bug in urbandict, and the
// message says so, so the user reports it rather than hunting for a mistake of theirs.
const std::string bug_report =
    "internal error, a bug in urbandict: please report it at the project's issue tracker, with the command, its "
    "version (urbandict --version) and the input if you can: ";

void remember(ud_context* ctx, int code, const char* message) {
  if (ctx == nullptr) return;
  ctx->code = code;
  try {
    ctx->message = urbandict::as_utf8(message);  // the header promises UTF-8, whatever a message quotes
  } catch (...) {
    ctx->message.clear();
  }
}

template <class Fn>
int guarded(ud_context* ctx, Fn&& fn) noexcept {
  try {
    fn();
    remember(ctx, UD_OK, "");
    return UD_OK;
  } catch (const urbandict::error& e) {
    // status::internal is reserved for what no input can cause: it is worded as a bug.
    if (e.code() == status::internal) {
      remember(ctx, UD_ERROR, (bug_report + e.what()).c_str());
      return UD_ERROR;
    }
    remember(ctx, static_cast<int>(e.code()), e.what());
    return static_cast<int>(e.code());
  } catch (const std::bad_alloc&) {
    remember(ctx, UD_NOMEM, "out of memory");
    return UD_NOMEM;
  } catch (const std::exception& e) {
    remember(ctx, UD_ERROR, (bug_report + e.what()).c_str());
    return UD_ERROR;
  } catch (...) {
    remember(ctx, UD_ERROR, (bug_report + "an unknown exception").c_str());
    return UD_ERROR;
  }
}

char* copy_out(const std::string& text) {
  char* out = static_cast<char*>(std::malloc(text.size() + 1));
  if (out == nullptr) throw std::bad_alloc();
  std::memcpy(out, text.c_str(), text.size() + 1);
  return out;
}

}  // namespace

extern "C" {

const char* ud_version(void) { return UD_VERSION; }
int ud_version_number(void) { return urbandict::version_number(); }
int ud_abi_version(void) { return UD_ABI_VERSION; }

int ud_context_new(ud_context** out) {
  if (out == nullptr) return UD_MISUSE;
  *out = nullptr;
  return guarded(nullptr, [&] {
    register_gdal_drivers();
    *out = new ud_context();
  });
}

void ud_context_free(ud_context* ctx) { delete ctx; }

const char* ud_errmsg(const ud_context* ctx) {
  if (ctx == nullptr) return "the urbandict context is NULL";
  return ctx->message.c_str();
}

int ud_errcode(const ud_context* ctx) { return ctx == nullptr ? UD_MISUSE : ctx->code; }

const char* ud_errstr(int status_code) {
  switch (status_code) {
    // BEGIN GENERATED status words: scripts/generate_status.py from schemas/v1/status.json
    case UD_OK: return "ok";
    case UD_ERROR: return "internal error";
    case UD_MISUSE: return "misuse of the interface";
    case UD_NOMEM: return "out of memory";
    case UD_BAD_REQUEST: return "bad request";
    case UD_INPUT_OPEN: return "input cannot be opened";
    case UD_INPUT_INVALID: return "input cannot be used";
    case UD_OUTPUT: return "output cannot be written";
    case UD_INTERRUPTED: return "user interrupt";
    // END GENERATED status words
    default: return "unknown status";
  }
}

void ud_free(void* p) { std::free(p); }

int ud_algorithms_json(ud_context* ctx, char** out_json) {
  if (out_json == nullptr) {
    remember(ctx, UD_MISUSE, "ud_algorithms_json: out_json is NULL");
    return UD_MISUSE;
  }
  *out_json = nullptr;
  return guarded(ctx, [&] { *out_json = copy_out(urbandict::request::algorithms_description().dump(2)); });
}

int ud_run(ud_context* ctx, const char* request_json, ud_progress_fn progress_fn, void* user_data, char** out_report_json) {
  if (out_report_json != nullptr) *out_report_json = nullptr;
  if (ctx == nullptr) return UD_MISUSE;
  if (request_json == nullptr) {
    remember(ctx, UD_MISUSE, "ud_run: request_json is NULL");
    return UD_MISUSE;
  }
  const int rc = guarded(ctx, [&] {
    const urbandict::progress progress(progress_fn, user_data, &ctx->cancel_requested);
    progress.check();  // a cancel sent before the run: nothing is opened
    register_gdal_drivers();
    const urbandict::log::scoped_sink sink(ctx->log_fn, ctx->log_user_data);
    const urbandict::scoped_thread_cap cap(ctx->threads);
    std::string report = urbandict::run::execute(request_json, progress);
    if (out_report_json != nullptr) *out_report_json = copy_out(report);
  });
  // Only here: a cancel that came before the run or during it has stopped it; one that comes
  // from now on is for the next run.
  ctx->cancel_requested.store(false);
  return rc;
}

int ud_cancel(ud_context* ctx) {
  if (ctx == nullptr) return UD_MISUSE;
  ctx->cancel_requested.store(true);
  return UD_OK;
}

int ud_set_log_callback(ud_context* ctx, ud_log_fn fn, void* user_data) {
  if (ctx == nullptr) return UD_MISUSE;
  ctx->log_fn = fn;
  ctx->log_user_data = fn != nullptr ? user_data : nullptr;
  remember(ctx, UD_OK, "");
  return UD_OK;
}

int ud_set_threads(ud_context* ctx, int threads) {
  if (ctx == nullptr) return UD_MISUSE;
  if (threads < 0) {
    remember(ctx, UD_MISUSE, ("ud_set_threads: threads must be 0 (one per hardware thread) or more, not " + std::to_string(threads)).c_str());
    return UD_MISUSE;
  }
  ctx->threads = threads;
  remember(ctx, UD_OK, "");
  return UD_OK;
}

int ud_check_request(ud_context* ctx, const char* request_json) {
  if (ctx == nullptr) return UD_MISUSE;
  if (request_json == nullptr) {
    remember(ctx, UD_MISUSE, "ud_check_request: request_json is NULL");
    return UD_MISUSE;
  }
  return guarded(ctx, [&] {
    register_gdal_drivers();
    const urbandict::log::scoped_sink sink(ctx->log_fn, ctx->log_user_data);
    urbandict::run::check(request_json);
  });
}

}  // extern "C"
