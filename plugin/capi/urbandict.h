/*
** urbandict.h — the C interface of urbandict.
**
** urbandict discovers a small dictionary of real city structures (parcels with their
** buildings) from which every parcel can be re-instantiated by a rotation and a translation
** within an error given in metres, and writes the result as ordinary GIS layers.
**
** This header is the whole contract between the engine and its hosts (the `urbandict`
** command-line tool, the Python binding, the QGIS Processing provider, your program).
** It is C99, and no C++ type or exception crosses it.
**
** STABILITY. The C interface is kept stable: a function, once released, keeps its name,
** its signature and its meaning. A changed signature gets a new name with a `_v2` suffix;
** the old one stays. UD_ABI_VERSION counts these interface revisions and is kept apart from
** the release version (UD_VERSION), which also moves for changes that do not touch this file.
**
** CONVENTIONS.
**  - Every function that can fail returns an int status code (UD_OK on success).
**  - Handles are opaque and come back through out-parameters.
**  - Strings in and out are UTF-8 and NUL-terminated.
**  - Memory returned to the caller is freed with ud_free(); the function's doc block says so.
**  - Error text lives in the context: ud_errmsg() gives the message of the last failed call
**    on that context.
**  - THREADS: a context is used by one thread at a time, except ud_cancel(), which any thread
**    may call. Different contexts are independent and may run in parallel threads. A run may
**    use worker threads of its own (ud_set_threads() caps them); callbacks are only ever called
**    on the thread that called ud_run().
**  - Requests are JSON documents validated against schemas/v1/request.schema.json and the
**    algorithm descriptions returned by ud_algorithms_json(); reports are JSON documents
**    described by schemas/v1/report.schema.json.
*/
#ifndef URBANDICT_H
#define URBANDICT_H

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#  if defined(URBANDICT_BUILDING)
#    define UD_API __declspec(dllexport)
#  else
#    define UD_API __declspec(dllimport)
#  endif
#else
#  define UD_API __attribute__((visibility("default")))
#endif

/*
** VERSIONS. UD_VERSION_NUMBER is major*1000000 + minor*1000 + patch of the release this
** header belongs to; ud_version_number() returns that of the library actually loaded, so a
** host can check that the two agree (as sqlite3_libversion_number() pairs with
** SQLITE_VERSION_NUMBER).
*/
/* BEGIN GENERATED version: scripts/generate_status.py from CMakeLists.txt's project(VERSION) */
#define UD_VERSION        "0.1.0"
#define UD_VERSION_MAJOR  0
#define UD_VERSION_MINOR  1
#define UD_VERSION_PATCH  0
/* END GENERATED version */
#define UD_VERSION_NUMBER (UD_VERSION_MAJOR * 1000000 + UD_VERSION_MINOR * 1000 + UD_VERSION_PATCH)
#define UD_ABI_VERSION    2

/*
** Release version of the loaded library, as text ("0.1.0").
** Ownership: static storage; do not free. Threads: any thread, any time.
*/
UD_API const char *ud_version(void);

/*
** Release version of the loaded library as UD_VERSION_NUMBER encodes it (0.1.0 -> 1000).
** Threads: any thread, any time.
*/
UD_API int ud_version_number(void);

/*
** Interface revision of the loaded library (the UD_ABI_VERSION it was built with). A host
** built against revision N runs with any library whose revision is N or more.
**   1: the first release.
**   2: ud_set_log_callback(), ud_set_threads(), ud_check_request(); a ud_cancel() sent before
**      ud_run() starts cancels that run (in revision 1 the run cleared it).
** Threads: any thread, any time.
*/
UD_API int ud_abi_version(void);

/*
** STATUS CODES, grouped in ranges as proj.h does: 1–9 the call itself, 10–19 the request,
** 20–29 the inputs, 30–39 the output, 40–49 the run's course. Declared once, in
** schemas/v1/status.json, as is the release version in CMakeLists.txt: the blocks marked
** GENERATED are written from them by scripts/generate_status.py.
*/
/* BEGIN GENERATED status codes: scripts/generate_status.py from schemas/v1/status.json */
#define UD_OK              0  /* success */
#define UD_ERROR           1  /* an internal error; the message says what */
#define UD_MISUSE          2  /* a NULL handle or out-parameter where one is required */
#define UD_NOMEM           3  /* out of memory */
#define UD_BAD_REQUEST    10  /* the request is not valid JSON or breaks its schema */
#define UD_INPUT_OPEN     20  /* an input file or layer cannot be opened */
#define UD_INPUT_INVALID  21  /* an input opened but cannot be used (wrong geometry type, no CRS, missing field...) */
#define UD_OUTPUT         30  /* the output cannot be written (exists, is an input, no permission, disk full...) */
#define UD_INTERRUPTED    40  /* the progress callback or ud_cancel() stopped the run; no output was left */
/* END GENERATED status codes */

/*
** Progress callback, in GDAL's shape (GDALProgressFunc): `complete` runs from 0 to 1,
** `message` is a short UTF-8 text or NULL, `user_data` is what the caller passed. Return
** non-zero to continue and 0 to cancel: the run stops at its next check, removes anything it
** was writing and returns UD_INTERRUPTED. It is called on the thread that called ud_run().
*/
typedef int (*ud_progress_fn)(double complete, const char *message, void *user_data);

/*
** Log callback, for warnings and notices as they happen, failed runs included: `level` is
** UD_LOG_WARNING or UD_LOG_NOTICE, `message` a UTF-8 text valid only during the call,
** `user_data` what the caller passed to ud_set_log_callback(). It is called on the thread that
** called ud_run() or ud_check_request(), never on a worker thread, and must not call into the
** same context.
**  - UD_LOG_WARNING: what the report lists in its `warnings` (curved geometries flattened, a
**    Shapefile without its .dbf, ...), and GDAL's warnings ("GDAL: ...", the first 100 of a
**    run). A successful run's report holds them too.
**  - UD_LOG_NOTICE: what a run did that is no problem (the features read from each input),
**    and GDAL's debug messages when CPL_DEBUG is on.
** PROJ's and GEOS's complaints are not passed on: each one that matters becomes the run's error
** or a repaired or rejected feature of the report.
*/
#define UD_LOG_WARNING 1
#define UD_LOG_NOTICE  2
typedef void (*ud_log_fn)(int level, const char *message, void *user_data);

/*
** An opaque context. It holds: the status code and message of the last call; the cancellation
** flag; the log callback and its user_data; the thread cap. Nothing else: the GEOS and PROJ
** contexts and the GDAL error handler of a run are made when it starts and freed when it
** returns.
*/
typedef struct ud_context ud_context;

/*
** Creates a context and stores it in *out. The first call in a process also registers GDAL's
** drivers (once).
** Returns: UD_OK; UD_MISUSE if out is NULL; UD_NOMEM (then *out is NULL).
** Ownership: the caller owns the context and frees it with ud_context_free().
** Threads: any thread. Create one context per thread that runs algorithms.
*/
UD_API int ud_context_new(ud_context **out);

/*
** Frees a context and everything it owns, its error text included (read ud_errmsg() first).
** NULL: ud_context_free(NULL) is a harmless no-op.
** Threads: not while a ud_run() on the same context is in progress (ud_cancel() it and wait
** for ud_run() to return first).
*/
UD_API void ud_context_free(ud_context *ctx);

/*
** The message of the last failed call on ctx, in UTF-8, or "" after a success. It names the
** file, layer, field or parameter concerned ("parameters.eps: must be greater than 0, not 0").
** Ownership: the text belongs to the context and stays valid until the next call on it; do
** not free it, copy it to keep it.
** NULL: ud_errmsg(NULL) returns a static message saying the context is NULL.
** Threads: the thread that uses ctx.
*/
UD_API const char *ud_errmsg(const ud_context *ctx);

/*
** The status code of the last call on ctx (UD_OK after a success).
** NULL: returns UD_MISUSE. Threads: the thread that uses ctx.
*/
UD_API int ud_errcode(const ud_context *ctx);

/*
** A static English description of a status code ("user interrupt" for UD_INTERRUPTED,
** "unknown status" for a value that is not a status code).
** Ownership: static storage; do not free. Threads: any thread, any time.
*/
UD_API const char *ud_errstr(int status);

/*
** Frees memory that a ud_ function returned to the caller: the report of ud_run() and the
** JSON of ud_algorithms_json(). Do not use free() for these, nor ud_free() for anything else.
** NULL: ud_free(NULL) is a harmless no-op. Threads: any thread.
*/
UD_API void ud_free(void *p);

/*
** The algorithms this library runs, as a JSON document (schemas/v1/algorithms.json,
** expanded): for each algorithm its id, description, parameters (id, description, type,
** default, range or choices, whether required) and outputs. Hosts build their forms and
** options from it.
** Returns: UD_OK; UD_MISUSE if out_json is NULL; UD_NOMEM.
** Ownership: on UD_OK *out_json is a NUL-terminated UTF-8 string the caller frees with
** ud_free(); on failure it is NULL.
** NULL: ctx may be NULL (then no error text is kept).
** Threads: any thread, with a context no other thread is using (or NULL).
*/
UD_API int ud_algorithms_json(ud_context *ctx, char **out_json);

/*
** Runs one algorithm. `request_json` is a JSON object
**     {"algorithm": "build", "parameters": {"parcels": "city.gpkg", "eps": 1.0, ...}}
** validated before anything is opened; a bad field is named in the error text.
** `progress` may be NULL; `user_data` is passed to it unchanged.
**
** On UD_OK, *out_report_json (if out_report_json is not NULL) receives the JSON report,
** which the caller frees with ud_free(). On failure *out_report_json is NULL, the status is
** returned and ud_errmsg(ctx) explains it. Inputs are opened read-only and never modified;
** an output is written to a temporary file beside its target and renamed only when
** complete, so it appears complete or not at all.
**
** Returns: UD_OK or the status of the failure (UD_BAD_REQUEST, UD_INPUT_OPEN,
** UD_INPUT_INVALID, UD_OUTPUT, UD_INTERRUPTED, UD_NOMEM, UD_ERROR).
** Ownership: the caller keeps request_json; the report belongs to the caller (ud_free()).
** NULL: ctx NULL -> UD_MISUSE (no message can be kept); request_json NULL -> UD_MISUSE with
** a message; out_report_json NULL discards the report.
** Threads: one call at a time per context; runs on the calling thread, and so does the
** progress callback; ud_cancel() may be called from another thread. Runs on different
** contexts are independent and may go on in parallel threads. A ud_cancel() sent before
** the call, or during it, makes it return UD_INTERRUPTED; the flag is cleared when the call
** returns, whatever its status.
*/
UD_API int ud_run(ud_context *ctx, const char *request_json, ud_progress_fn progress,
                  void *user_data, char **out_report_json);

/*
** Asks the run in progress on ctx to stop at its next check (it then returns
** UD_INTERRUPTED and leaves no output). The run checks at every progress call and in its
** per-feature loops, whether or not a callback was given.
** Returns: UD_OK; UD_MISUSE for NULL.
** Threads: any thread, at any time while ctx exists. A cancel sent when no run is in
** progress is kept for the next ud_run() on ctx, which then returns UD_INTERRUPTED at once,
** having opened nothing; the flag is cleared when that ud_run() returns. So a host may cancel
** from another thread just before or while ud_run() starts, and nothing is lost; one that
** cancelled a run that completed anyway, and does not want its next run cancelled, uses a
** fresh context for it.
*/
UD_API int ud_cancel(ud_context *ctx);

/*
** Sets the log callback of ctx (see ud_log_fn) for its later calls of ud_run() and
** ud_check_request(); fn NULL removes it (then messages reach only the report). Replaces any
** earlier callback. user_data is passed to fn unchanged.
** Returns: UD_OK; UD_MISUSE for a NULL ctx.
** Ownership: the caller keeps user_data alive while the callback is set.
** Threads: the thread that uses ctx, not during a ud_run() on it. Since ABI 2.
*/
UD_API int ud_set_log_callback(ud_context *ctx, ud_log_fn fn, void *user_data);

/*
** Caps the threads a ud_run() on ctx uses, the calling thread included: 1 runs everything on
** the calling thread, 0 (the default) uses one per hardware thread. The output and the report,
** less its `timing` members, are the same whatever the cap; only the time changes.
** Returns: UD_OK; UD_MISUSE for a NULL ctx or threads < 0 (with a message; the cap is kept).
** Threads: the thread that uses ctx, not during a ud_run() on it. Since ABI 2.
*/
UD_API int ud_set_threads(ud_context *ctx, int threads);

/*
** Checks a request as ud_run() would before it reads any feature, without running it: valid
** JSON and schema (types, ranges, required and exclusive parameters), inputs that exist and
** are no FIFO, device or socket, outputs that can be written and are none of the inputs (nor
** exist, unless overwrite), a result a cut or synthesize reads, an assume_crs PROJ knows.
** Nothing is written. A request that passes may still fail when run, on what only reading the
** features shows (a layer that is not there, no usable polygon).
** Returns: UD_OK, or the status ud_run() would return for the first problem (UD_BAD_REQUEST,
** UD_INPUT_OPEN, UD_INPUT_INVALID, UD_OUTPUT, UD_NOMEM, UD_ERROR), with ud_errmsg(ctx) the
** message ud_run() would give.
** Ownership: the caller keeps request_json.
** NULL: ctx NULL -> UD_MISUSE; request_json NULL -> UD_MISUSE with a message.
** Threads: the thread that uses ctx; the log callback is called on it. It neither reads nor
** clears the cancellation flag. Since ABI 2.
*/
UD_API int ud_check_request(ud_context *ctx, const char *request_json);

#ifdef __cplusplus
}
#endif

#endif /* URBANDICT_H */
