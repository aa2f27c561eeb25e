"""urbandict: a Python binding of the urbandict C ABI (plugin/capi/urbandict.h), by ctypes.

It needs nothing but the standard library and liburbandict, so it runs with Debian's
/usr/bin/python3 next to GDAL's bindings, and inside QGIS. The library is looked for, in order:

1. the file named by the URBANDICT_LIBRARY environment variable;
2. liburbandict.so.1 (or liburbandict.so) in the folder of this module (the QGIS plugin zip
   ships the two side by side);
3. the library directory of the prefix this module was installed into (``cmake --install``
   writes that directory into the installed copy, see _INSTALL_LIBDIR);
4. the dynamic linker's own search (ldconfig, LD_LIBRARY_PATH).

    import urbandict
    report = urbandict.run("inspect", {"parcels": "sample_gpkg/bubenec.gpkg",
                                       "parcels_layer": "plots"})
    print(report["structures"]["count"])

A failed call raises urbandict.Error carrying the engine's message and status code;
a cancelled run raises urbandict.Interrupted (a subclass); a library that cannot be found or
loaded raises urbandict.LibraryError (a subclass), naming the files tried and any shared
library they need that is missing.
"""

import ctypes
import ctypes.util
import json
import os
import re
import threading

# urbandict.distributed (python3 -m urbandict.distributed) lives beside this module, in
# urbandict_submodules/: a module with a __path__ takes submodules as a package does, and this
# one stays the single file the QGIS plugin ships.
__path__ = [os.path.join(os.path.dirname(os.path.abspath(__file__)), "urbandict_submodules")]

__all__ = [
    "Error", "Interrupted", "LibraryError", "Context", "library_path", "load_library", "version",
    "version_number", "abi_version", "errstr", "algorithms", "run", "check",
    "LOG_WARNING", "LOG_NOTICE", "OK", "ERROR", "MISUSE", "NOMEM", "BAD_REQUEST", "INPUT_OPEN", "INPUT_INVALID",
    "OUTPUT", "INTERRUPTED",
]

# Status codes, as in urbandict.h (both written from schemas/v1/status.json).
# BEGIN GENERATED status codes: scripts/generate_status.py from schemas/v1/status.json
OK = 0
ERROR = 1
MISUSE = 2
NOMEM = 3
BAD_REQUEST = 10
INPUT_OPEN = 20
INPUT_INVALID = 21
OUTPUT = 30
INTERRUPTED = 40
# END GENERATED status codes

# The interface revision this module was written for (UD_ABI_VERSION). A library with a
# higher revision still serves it: released functions never change (urbandict.h, STABILITY).
ABI_VERSION = 2

# Log levels, as in urbandict.h (UD_LOG_WARNING, UD_LOG_NOTICE).
LOG_WARNING = 1
LOG_NOTICE = 2

# Replaced by `cmake --install` with the absolute library directory of the install prefix.
_INSTALL_LIBDIR = None

_LIBRARY_NAMES = ("liburbandict.so.1", "liburbandict.so")

_PROGRESS_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_char_p, ctypes.c_void_p)
_LOG_FN = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.c_char_p, ctypes.c_void_p)


# The words of each status code, as ud_errstr() gives them (the binding test checks that the
# two agree). An Error words its status from here, not from the library: the library may be
# the very thing that failed to load, and an error must never fail to say what it is.
_STATUS_WORDS = {
    # BEGIN GENERATED status words: scripts/generate_status.py from schemas/v1/status.json
    OK: "ok",
    ERROR: "internal error",
    MISUSE: "misuse of the interface",
    NOMEM: "out of memory",
    BAD_REQUEST: "bad request",
    INPUT_OPEN: "input cannot be opened",
    INPUT_INVALID: "input cannot be used",
    OUTPUT: "output cannot be written",
    INTERRUPTED: "user interrupt",
    # END GENERATED status words
}


class Error(Exception):
    """A failed urbandict call: ``message`` is the engine's text, ``code`` its status code."""

    def __init__(self, message, code=ERROR):
        self.message = message
        self.code = code
        super().__init__(message)

    @property
    def status(self):
        """The status code in words (as ud_errstr gives them), e.g. 'bad request'."""
        return _STATUS_WORDS.get(self.code, "unknown status")

    def __str__(self):
        return "%s (%s, status %d)" % (self.message, self.status, self.code)


class Interrupted(Error):
    """The run was cancelled (by the progress callback or Context.cancel()); no output was left."""


class LibraryError(Error):
    """liburbandict was not found, or the dynamic linker could not load it.

    ``message`` says which files were tried and why each failed; ``missing`` lists the shared
    libraries the linker named as not found (e.g. ['libGeographicLib.so.23']), so that a host
    can say what to install.
    """

    def __init__(self, message, missing=()):
        self.missing = list(missing)
        super().__init__(message, ERROR)

    def __str__(self):
        return self.message


# How glibc's dynamic linker names a dependency it cannot find.
_MISSING_LIBRARY = re.compile(r"([^\s:]+\.so[.0-9]*): cannot open shared object file")


def _candidates():
    explicit = os.environ.get("URBANDICT_LIBRARY")
    if explicit:
        # An explicit choice is final: falling back silently would hide a wrong path.
        return [explicit]
    found = []
    here = os.path.dirname(os.path.abspath(__file__))
    for folder in filter(None, (here, _INSTALL_LIBDIR)):
        found += [os.path.join(folder, name) for name in _LIBRARY_NAMES]
    found = [p for p in found if os.path.exists(p)]
    system = ctypes.util.find_library("urbandict")
    if system:
        found.append(system)
    return found


def library_path():
    """The path of the library this module loads (or would load), or None if none is found."""
    if _lib is not None:
        return _lib._name
    candidates = _candidates()
    return candidates[0] if candidates else None


_lib = None
_lib_lock = threading.Lock()


def load_library():
    """Loads liburbandict once and returns the ctypes handle; raises Error if it cannot."""
    global _lib
    with _lib_lock:
        if _lib is not None:
            return _lib
        candidates = _candidates()
        if not candidates:
            raise LibraryError("liburbandict not found: set URBANDICT_LIBRARY to its path, or put "
                               "liburbandict.so.1 next to %s" % os.path.abspath(__file__))
        failures = []
        missing = []
        for path in candidates:
            try:
                lib = ctypes.CDLL(path)
                break
            except OSError as e:
                failures.append("%s: %s" % (path, e))
                missing += [m for m in _MISSING_LIBRARY.findall(str(e)) if m not in missing]
        else:
            message = "liburbandict cannot be loaded: " + "; ".join(failures)
            if missing:
                message += (". It needs %s, which the dynamic linker does not find: install the "
                            "package that provides %s (on Debian: apt-file search %s)"
                            % (", ".join(missing), "it" if len(missing) == 1 else "them",
                               missing[0]))
            raise LibraryError(message, missing)
        try:
            _declare(lib)
        except AttributeError as e:
            raise LibraryError("%s is not a liburbandict this module can use: %s" % (path, e))
        if lib.ud_abi_version() < ABI_VERSION:
            raise LibraryError("%s has ABI version %d; this module needs %d or later"
                               % (path, lib.ud_abi_version(), ABI_VERSION))
        _lib = lib
        return lib


def _declare(lib):
    ctx_p = ctypes.c_void_p
    # Returned strings that the caller frees come back as c_void_p, not c_char_p: ctypes would
    # convert a c_char_p to bytes and lose the pointer ud_free() needs.
    signatures = {
        "ud_version": ([], ctypes.c_char_p),
        "ud_version_number": ([], ctypes.c_int),
        "ud_abi_version": ([], ctypes.c_int),
        "ud_context_new": ([ctypes.POINTER(ctx_p)], ctypes.c_int),
        "ud_context_free": ([ctx_p], None),
        "ud_errmsg": ([ctx_p], ctypes.c_char_p),
        "ud_errcode": ([ctx_p], ctypes.c_int),
        "ud_errstr": ([ctypes.c_int], ctypes.c_char_p),
        "ud_free": ([ctypes.c_void_p], None),
        "ud_algorithms_json": ([ctx_p, ctypes.POINTER(ctypes.c_void_p)], ctypes.c_int),
        "ud_run": ([ctx_p, ctypes.c_char_p, _PROGRESS_FN, ctypes.c_void_p,
                    ctypes.POINTER(ctypes.c_void_p)], ctypes.c_int),
        "ud_cancel": ([ctx_p], ctypes.c_int),
        "ud_set_log_callback": ([ctx_p, _LOG_FN, ctypes.c_void_p], ctypes.c_int),
        "ud_set_threads": ([ctx_p, ctypes.c_int], ctypes.c_int),
        "ud_check_request": ([ctx_p, ctypes.c_char_p], ctypes.c_int),
    }
    for name, (args, result) in signatures.items():
        fn = getattr(lib, name)
        fn.argtypes = args
        fn.restype = result


def _take_string(lib, pointer):
    """Copies a string the library returned and frees the library's copy."""
    if not pointer:
        return None
    try:
        return ctypes.string_at(pointer).decode("utf-8")
    finally:
        lib.ud_free(pointer)


def version():
    """The release version of the loaded library, e.g. '0.1.0'."""
    return load_library().ud_version().decode("utf-8")


def version_number():
    """The release version as major*1000000 + minor*1000 + patch."""
    return load_library().ud_version_number()


def abi_version():
    """The interface revision of the loaded library (UD_ABI_VERSION)."""
    return load_library().ud_abi_version()


def errstr(code):
    """The English description of a status code, e.g. errstr(40) == 'user interrupt'."""
    return load_library().ud_errstr(int(code)).decode("utf-8")


class Context:
    """An urbandict context (ud_context): runs one algorithm at a time.

    Use one context per thread that runs; cancel() may be called from any thread. Close it
    with close() or a ``with`` block (it is also closed when garbage-collected).
    """

    def __init__(self):
        self._lib = load_library()
        handle = ctypes.c_void_p()
        code = self._lib.ud_context_new(ctypes.byref(handle))
        if code != OK:
            raise Error("ud_context_new failed: " + errstr(code), code)
        self._handle = handle
        self._running = threading.Lock()
        self._log = None  # the ctypes callback, held while the library may call it
        self._log_raised = []

    def close(self):
        """Frees the context. Harmless if already closed; must not be called during a run."""
        handle, self._handle = getattr(self, "_handle", None), None
        if handle:
            self._lib.ud_context_free(handle)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        self.close()

    def _check_open(self):
        if not self._handle:
            raise Error("the urbandict context is closed", MISUSE)

    def _raise_last(self, code):
        message = self._lib.ud_errmsg(self._handle).decode("utf-8", "replace")
        raise (Interrupted if code == INTERRUPTED else Error)(message or errstr(code), code)

    def algorithms_json(self):
        """The algorithm descriptions as the JSON text ud_algorithms_json() returns."""
        self._check_open()
        out = ctypes.c_void_p()
        code = self._lib.ud_algorithms_json(self._handle, ctypes.byref(out))
        if code != OK:
            self._raise_last(code)
        return _take_string(self._lib, out)

    def algorithms(self):
        """The algorithm descriptions as a list of dicts (id, description, parameters, outputs...)."""
        return json.loads(self.algorithms_json())["algorithms"]

    def set_log(self, log):
        """Sets the callback that hears warnings and notices as they happen, failed runs
        included: ``log(level, message)`` with level LOG_WARNING or LOG_NOTICE, on the thread
        that runs. None removes it. If it raises, the run goes on and the exception is raised
        when the run returns."""
        self._check_open()
        if log is None:
            self._lib.ud_set_log_callback(self._handle, _LOG_FN(), None)
            self._log = None
            return

        def trampoline(level, message, _user_data):
            try:
                log(level, message.decode("utf-8", "replace") if message else "")
            except BaseException as e:  # nothing may propagate into C
                self._log_raised.append(e)

        callback = _LOG_FN(trampoline)
        code = self._lib.ud_set_log_callback(self._handle, callback, None)
        if code != OK:
            self._raise_last(code)
        self._log = callback

    def set_threads(self, threads):
        """Caps the threads a run on this context uses (1: the calling thread only; 0, the
        default: one per hardware thread). The output does not depend on it."""
        self._check_open()
        code = self._lib.ud_set_threads(self._handle, int(threads))
        if code != OK:
            self._raise_last(code)

    def check(self, algorithm, parameters=None):
        """Checks a request as a run would before it reads any feature, without running it;
        raises Error (with the message run() would give) for the first problem."""
        self.check_json(json.dumps({"algorithm": algorithm, "parameters": dict(parameters or {})}))

    def check_json(self, request_json):
        """check() for a request given as JSON text."""
        self._check_open()
        if isinstance(request_json, str):
            request_json = request_json.encode("utf-8")
        del self._log_raised[:]
        code = self._lib.ud_check_request(self._handle, request_json)
        if code != OK:
            self._raise_last(code)
        self._raise_log_error()

    def _raise_log_error(self):
        if self._log_raised:
            raised, self._log_raised[:] = self._log_raised[0], []
            raise raised

    def run(self, algorithm, parameters=None, progress=None):
        """Runs one algorithm and returns its report as a dict.

        ``parameters`` maps parameter ids to values (see algorithms()). ``progress``, if given,
        is called as ``progress(fraction, message)`` with fraction from 0 to 1, on the calling
        thread; returning False (not None) cancels the run. If it raises, the run is cancelled
        and its exception is re-raised here, chained to the Interrupted error.
        """
        request = {"algorithm": algorithm, "parameters": dict(parameters or {})}
        return json.loads(self.run_json(json.dumps(request), progress))

    def run_json(self, request_json, progress=None):
        """Runs a request given as JSON text and returns the report as JSON text."""
        self._check_open()
        if isinstance(request_json, str):
            request_json = request_json.encode("utf-8")
        raised = []

        def trampoline(complete, message, _user_data):
            # Nothing may propagate into C: an exception here would be lost inside ctypes
            # and the run would go on. It is kept, the run stopped, and it is raised after.
            try:
                text = message.decode("utf-8", "replace") if message else ""
                return 0 if progress(complete, text) is False else 1
            except BaseException as e:  # KeyboardInterrupt too: it should stop the run
                raised.append(e)
                return 0

        # The CFUNCTYPE object is held by this frame for the whole ud_run() call; were it
        # collected mid-run, the library would call freed memory.
        callback = _PROGRESS_FN(trampoline) if progress is not None else _PROGRESS_FN()
        out = ctypes.c_void_p()
        if not self._running.acquire(blocking=False):
            raise Error("this context is already running; use one context per thread", MISUSE)
        del self._log_raised[:]
        try:
            code = self._lib.ud_run(self._handle, request_json, callback, None, ctypes.byref(out))
        finally:
            self._running.release()
        if code != OK:
            try:
                self._raise_last(code)
            except Error as e:
                if raised:
                    raise e from raised[0]
                raise
        report = _take_string(self._lib, out)
        self._raise_log_error()
        if raised:
            # The run finished before it saw the request to stop (the last progress call comes
            # after the output is published); the callback's exception must not be lost.
            raise raised[0]
        return report

    def cancel(self):
        """Asks the run in progress on this context to stop; safe from any thread."""
        handle = self._handle
        if handle:
            self._lib.ud_cancel(handle)


def algorithms():
    """The algorithm descriptions of the loaded library (a list of dicts)."""
    with Context() as ctx:
        return ctx.algorithms()


def run(algorithm, parameters=None, progress=None, log=None, threads=0):
    """Runs one algorithm in a fresh context and returns the report (see Context.run,
    Context.set_log and Context.set_threads)."""
    with Context() as ctx:
        if log is not None:
            ctx.set_log(log)
        ctx.set_threads(threads)
        return ctx.run(algorithm, parameters, progress)


def check(algorithm, parameters=None):
    """Checks a request without running it (see Context.check)."""
    with Context() as ctx:
        ctx.check(algorithm, parameters)
