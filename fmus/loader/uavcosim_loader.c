/*
 * uavcosim_loader.c -- the FMI 2.0 Co-Simulation entry points of every uavcosim FMU (linux64).
 *
 * The FMU's Python code runs in pythonfmu's export library (binaries/linux64/pythonfmu-export.so),
 * which calls the Python C API but does not link libpython: it only loads into a process that
 * already has an interpreter. This library is what the host loads (<modelIdentifier>.so). On the
 * first fmi2Instantiate it makes sure a CPython >= 3.11 is in the process, then loads pythonfmu's
 * library next to it and forwards every fmi2 call to it.
 *
 * Where the interpreter comes from, in this order:
 *   1. the host's own: a process that already has Py_IsInitialized (an importer written in
 *      Python such as fmpy); it must be >= 3.11, another libpython cannot be added beside it;
 *   2. $UAVCOSIM_PYTHON_LIBRARY: a path (or soname) of libpython; when set, nothing else is tried;
 *   3. the library of the interpreter that built the FMU (UAVCOSIM_RECORDED_LIBPYTHON, compiled in);
 *   4. the usual sonames libpython3.11.so.1.0 ... libpython3.14.so.1.0 (the dynamic linker's path).
 * It is loaded RTLD_GLOBAL so that pythonfmu's library and Python's extension modules resolve
 * against it; pythonfmu's library initialises it when the host has none. When nothing fits,
 * fmi2Instantiate logs what it tried and what to install or set, and returns NULL.
 *
 * The home (sys.prefix) of an interpreter it loaded itself is that library's own installation,
 * whatever PATH says: left alone, CPython derives its prefix from the first `python3` on PATH, and
 * in a host started with `env -i PATH=/usr/bin:/bin` on a machine whose FMUs were built by another
 * CPython (pyenv, conda, a venv) that is the system's standard library, not the library's
 * ("No module named 'math'"). Before pythonfmu initialises it, the loader calls Py_SetPythonHome with
 *   a. $PYTHONHOME if set (the user's explicit choice, which CPython would take anyway), else
 *   b. the home recorded at build (UAVCOSIM_RECORDED_PYTHONHOME) when the recorded library was
 *      loaded and that folder has the library's standard library (lib/python3.X/os.py), else
 *   c. the first of the library's real folder's parent and grandparent that has it
 *      (<prefix>/lib/libpython3.X.so, Debian's <prefix>/lib/<multiarch>/libpython3.X.so).
 * If none has it, CPython's own search decides (and the log message says so).
 *
 * Per instance, the host's callbacks are kept and pythonfmu gets a logger of ours: it formats the
 * message (FMI loggers take printf-style arguments) and hands it to the host's logger with that
 * host environment, '%' escaped, so every instance's messages reach its own importer callback.
 * When it loaded libpython itself, the first instance with logging on is told which (fmi2OK).
 *
 * Fast path (fmi2GetReal, fmi2SetReal, fmi2DoStep): pythonfmu's library spends about 1.5 us a call
 * around the Python method (format strings parsed per value and per call, the method looked up
 * by name, three strings built to empty the log queue). Our components' base class
 * (fmus/components/base.py, register_with_loader) hands each instance it constructs inside
 * pythonfmu's wrapper to this loader through the module LOADER_REGISTRY, keyed by the thread
 * that constructs it; fmi2Instantiate takes it from there and keeps the instance's bound methods
 * get_real, set_real, do_step and its log queue. Those three calls then go to the same Python
 * methods directly, with the same arguments (lists of ints and floats; two floats) and the same
 * handling of the result; everything else, and every case that is not plain success, goes
 * through pythonfmu as before:
 *   - messages the call queued: relayed by pythonfmu itself right after (an fmi2GetReal of no
 *     variables, which runs get_real([]) and empties the queue through pythonfmu's logger, its
 *     debug-logging and category filter included), so they reach the host as before;
 *   - get_real/set_real raising (a bad value reference): the queue is emptied of what the first
 *     attempt said and the call is made again through pythonfmu, which reports it its way (both
 *     methods only read or assign the same values again);
 *   - do_step returning False: fmi2Discard, with fmi2LastSuccessfulTime and fmi2Terminated as
 *     pythonfmu would set them (its fmi2DoStep); this loader answers those two status inquiries
 *     for an instance with a fast path and keeps them for both paths. do_step raising (base.py
 *     catches everything, so only e.g. memory exhaustion): fmi2Fatal with a message.
 * fmi2Reset takes the new Python instance pythonfmu constructs. UAVCOSIM_LOADER_FAST=0 in the
 * environment turns the fast path off (everything through pythonfmu, for comparison).
 *
 * Build: cc -shared -fPIC -O2 -I<FMI 2.0 headers> [-DUAVCOSIM_RECORDED_LIBPYTHON='"path"']
 *        [-DUAVCOSIM_RECORDED_PYTHONHOME='"prefix"']
 *        uavcosim_loader.c -o <modelIdentifier>.so -ldl -lpthread
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <wchar.h>

#include "fmi2Functions.h"

#ifndef UAVCOSIM_RECORDED_LIBPYTHON
#define UAVCOSIM_RECORDED_LIBPYTHON ""
#endif
#ifndef UAVCOSIM_RECORDED_PYTHONHOME
#define UAVCOSIM_RECORDED_PYTHONHOME ""
#endif
#define WRAPPER_FILE "pythonfmu-export.so"
#define MIN_MINOR 11 /* CPython 3.11: the bundled code needs tomllib */

/* ------------------------------------------------------------------ pythonfmu's entry points */
#define FMI_FUNCTIONS(X)                                                                        \
    X(SetDebugLogging) X(Instantiate) X(FreeInstance) X(SetupExperiment)                        \
    X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal)       \
    X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) X(SetBoolean)             \
    X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize)        \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative)                     \
    X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep) X(CancelStep) X(GetStatus) \
    X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

static struct {
#define FIELD(name) fmi2##name##TYPE *name;
    FMI_FUNCTIONS(FIELD)
#undef FIELD
} W;

static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static int g_loaded = 0;          /* W is filled */
static char g_problem[4096] = ""; /* why loading failed (kept: every later instantiate reports it) */
static char g_origin[2 * PATH_MAX + 1400] = "";  /* which libpython this loader loaded (empty in a Python host) */
static int g_origin_told = 0;     /* logged once per process, to the first instance with logging on */

typedef void PyObj; /* a CPython object (this file does not include Python.h) */

typedef struct {
    fmi2Component inner;                     /* pythonfmu's instance */
    fmi2CallbackFunctions host;              /* the importer's callbacks */
    fmi2CallbackFunctions relay;             /* given to pythonfmu: our logger, env = this record */
    char name[256];                          /* the instance name, for our own messages */
    PyObj *get_real, *set_real, *do_step;    /* the Python instance's bound methods; NULL: no fast path */
    PyObj *queue;                            /* its log queue (a list) */
    double last_successful_time;             /* fmi2LastSuccessfulTime, as pythonfmu's fmi2DoStep sets it */
    int wants_to_terminate;                  /* fmi2Terminated, likewise */
} Instance;

#define INNER(c) (((Instance *)(c))->inner)

static void append(char *buf, size_t size, const char *fmt, ...) {
    size_t used = strlen(buf);
    if (used + 1 >= size) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf + used, size - used, fmt, ap);
    va_end(ap);
}

/* "3.11.7 (main, ...)" -> 0 if at least 3.MIN_MINOR; otherwise a reason in `why`. */
static int check_version(void *lib, const char *what, char *why, size_t size) {
    const char *(*get_version)(void) = (const char *(*)(void))dlsym(lib, "Py_GetVersion");
    int major = 0, minor = 0, micro = 0;
    if (get_version == NULL || sscanf(get_version(), "%d.%d.%d", &major, &minor, &micro) < 2) {
        snprintf(why, size, "%s: not a CPython library (no Py_GetVersion)", what);
        return -1;
    }
    if (major != 3 || minor < MIN_MINOR) {
        snprintf(why, size, "%s is CPython %d.%d, but this FMU needs CPython >= 3.%d", what, major, minor, MIN_MINOR);
        return -1;
    }
    snprintf(why, size, "CPython %d.%d.%d", major, minor, micro);
    return 0;
}

/* 1 if `home` holds the standard library of CPython 3.`minor` (its landmark lib/python3.X/os.py). */
static int has_stdlib(const char *home, int minor) {
    char landmark[PATH_MAX + 32];
    snprintf(landmark, sizeof landmark, "%s/lib/python3.%d/os.py", home, minor);
    return access(landmark, R_OK) == 0;
}

/* The installation `lib` belongs to: the parent or grandparent of its real folder with the
 * standard library; 0 and `home` filled, or -1. */
static int home_of_library(void *lib, int minor, char *home, size_t size) {
    Dl_info info;
    char real[PATH_MAX];
    void *sym = dlsym(lib, "Py_GetVersion");
    if (sym == NULL || dladdr(sym, &info) == 0 || info.dli_fname == NULL || realpath(info.dli_fname, real) == NULL)
        return -1;
    for (int up = 0; up < 3; up++) { /* the library's folder, then its parent, then its grandparent */
        char *slash = strrchr(real, '/');
        if (slash == NULL || slash == real) return -1;
        *slash = '\0';
        if (up > 0 && has_stdlib(real, minor)) {
            snprintf(home, size, "%s", real);
            return 0;
        }
    }
    return -1;
}

/* Tell the interpreter in `lib` (not initialised yet) its home, as the header says; the choice is
 * appended to `note` for the log message. */
static void set_home(void *lib, int minor, int recorded, char *note, size_t size) {
    static char home[PATH_MAX]; /* CPython keeps the pointer given to Py_SetPythonHome */
    const char *how;
    const char *env = getenv("PYTHONHOME");
    if (env != NULL && env[0] != '\0') {
        snprintf(note, size, "home %s ($PYTHONHOME)", env);
        return; /* CPython reads it itself */
    }
    if (recorded && UAVCOSIM_RECORDED_PYTHONHOME[0] != '\0' && has_stdlib(UAVCOSIM_RECORDED_PYTHONHOME, minor)) {
        snprintf(home, sizeof home, "%s", UAVCOSIM_RECORDED_PYTHONHOME);
        how = "recorded at build";
    } else if (home_of_library(lib, minor, home, sizeof home) == 0) {
        how = "the library's installation";
    } else {
        snprintf(note, size, "home not found beside the library (no lib/python3.%d/os.py): CPython's own search, "
                 "from the python3 on PATH; set PYTHONHOME if the FMU cannot import", minor);
        return;
    }
    wchar_t *(*decode)(const char *, size_t *) = (wchar_t *(*)(const char *, size_t *))dlsym(lib, "Py_DecodeLocale");
    void (*set)(const wchar_t *) = (void (*)(const wchar_t *))dlsym(lib, "Py_SetPythonHome");
    wchar_t *wide = decode != NULL ? decode(home, NULL) : NULL; /* never freed: CPython keeps it */
    if (set == NULL || wide == NULL) {
        snprintf(note, size, "home %s (%s) could not be set (no Py_SetPythonHome in this CPython): "
                 "set PYTHONHOME to it if the FMU cannot import", home, how);
        return;
    }
    set(wide);
    snprintf(note, size, "home %s (%s)", home, how);
}

/* Load a libpython RTLD_GLOBAL, check its version and set its home; 0 on success, else a reason appended. */
static int try_library(const char *name, const char *origin, int recorded) {
    char why[1024], home[PATH_MAX + 300];
    void *lib = dlopen(name, RTLD_NOW | RTLD_GLOBAL);
    if (lib == NULL) {
        append(g_problem, sizeof g_problem, "\n  %s: %s", origin, dlerror());
        return -1;
    }
    if (check_version(lib, name, why, sizeof why) != 0) {
        append(g_problem, sizeof g_problem, "\n  %s: %s", origin, why);
        dlclose(lib);
        return -1;
    }
    int major = 0, minor = 0;
    sscanf(why, "CPython %d.%d", &major, &minor);
    set_home(lib, minor, recorded, home, sizeof home);
    snprintf(g_origin, sizeof g_origin, "loaded %s from %s (%s), %s", why, name, origin, home);
    return 0;
}

static int find_python(void) {
    static const char *sonames[] = {"libpython3.11.so.1.0", "libpython3.12.so.1.0", "libpython3.13.so.1.0",
                                    "libpython3.14.so.1.0", NULL};
    char why[1024];
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized") != NULL) { /* the host has an interpreter */
        if (check_version(RTLD_DEFAULT, "the host process's Python", why, sizeof why) == 0) return 0;
        snprintf(g_problem, sizeof g_problem, "%s; a second interpreter cannot be loaded beside it. "
                 "Run the FMU from an importer with CPython >= 3.%d, or from a host without Python.", why, MIN_MINOR);
        return -1;
    }
    snprintf(g_problem, sizeof g_problem, "no CPython >= 3.%d shared library found. Tried:", MIN_MINOR);
    const char *env = getenv("UAVCOSIM_PYTHON_LIBRARY");
    if (env != NULL && env[0] != '\0') {
        if (try_library(env, "$UAVCOSIM_PYTHON_LIBRARY", 0) == 0) return 0;
        append(g_problem, sizeof g_problem, "\nFix or unset UAVCOSIM_PYTHON_LIBRARY (it names the libpython to use).");
        return -1;
    }
    append(g_problem, sizeof g_problem, "\n  $UAVCOSIM_PYTHON_LIBRARY: not set");
    if (UAVCOSIM_RECORDED_LIBPYTHON[0] != '\0' && try_library(UAVCOSIM_RECORDED_LIBPYTHON, "recorded at build", 1) == 0)
        return 0;
    for (const char **s = sonames; *s != NULL; s++)
        if (try_library(*s, "soname", 0) == 0) return 0;
    append(g_problem, sizeof g_problem,
           "\nInstall CPython >= 3.%d with its shared library (e.g. Debian/Ubuntu: apt install libpython3.11), "
           "or set UAVCOSIM_PYTHON_LIBRARY to the path of libpython3.X.so.1.0.", MIN_MINOR);
    return -1;
}

/* pythonfmu 0.7's library releases its interpreter state twice at exit: its C++ static
 * shared_ptr is destroyed by the exit handlers (registered when the library loaded), then its ELF
 * destructor (run later, by _dl_fini) resets that destroyed shared_ptr again, decrementing a count
 * in freed memory. Mostly harmless, now and then a heap corruption ("corrupted double-linked
 * list") at the exit of any process that instantiated the FMU. An exit handler registered after
 * the library loaded runs before its static destructors: it releases the state once, through the
 * library's own finalizePythonInterpreter, and both later resets find it empty. This binary is
 * pinned (RTLD_NODELETE) so that a host unloading it cannot run that handler early: in a host
 * without Python the release finalizes the interpreter, which cannot be initialized again. */
static void (*g_wrapper_finalize)(void) = NULL;

static void finalize_wrapper(void) {
    if (g_wrapper_finalize != NULL) g_wrapper_finalize();
}

static void order_wrapper_exit(void *lib) {
    Dl_info self;
    g_wrapper_finalize = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (g_wrapper_finalize == NULL) return; /* another pythonfmu: nothing to order */
    if (dladdr((void *)&order_wrapper_exit, &self) == 0 || self.dli_fname == NULL ||
        dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE) == NULL || atexit(finalize_wrapper) != 0)
        g_wrapper_finalize = NULL; /* not pinned: leave pythonfmu's own order */
}

static int load_wrapper(void) {
    Dl_info info;
    char path[4096];
    if (dladdr((void *)&load_wrapper, &info) == 0 || info.dli_fname == NULL) {
        snprintf(g_problem, sizeof g_problem, "cannot locate this FMU's own binary (dladdr failed)");
        return -1;
    }
    snprintf(path, sizeof path, "%s", info.dli_fname);
    char *slash = strrchr(path, '/');
    if (slash != NULL) slash[1] = '\0'; else path[0] = '\0';
    append(path, sizeof path, "%s", WRAPPER_FILE);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        snprintf(g_problem, sizeof g_problem, "cannot load pythonfmu's library %s: %s", path, dlerror());
        return -1;
    }
#define RESOLVE(name)                                                                              \
    if ((W.name = (fmi2##name##TYPE *)dlsym(lib, "fmi2" #name)) == NULL) {                         \
        snprintf(g_problem, sizeof g_problem, "%s does not export fmi2" #name, path);              \
        return -1;                                                                                 \
    }
    FMI_FUNCTIONS(RESOLVE)
#undef RESOLVE
    order_wrapper_exit(lib);
    return 0; /* never unloaded: the interpreter may hold references into it until exit */
}

/* 0 when pythonfmu's library is ready; loads it (and an interpreter) once per process. */
static int ensure_loaded(void) {
    pthread_mutex_lock(&g_lock);
    if (!g_loaded && g_problem[0] == '\0') {
        if (find_python() == 0 && load_wrapper() == 0) {
            g_loaded = 1;
            g_problem[0] = '\0'; /* candidates tried before the one that worked */
        }
    }
    int ok = g_loaded;
    pthread_mutex_unlock(&g_lock);
    return ok ? 0 : -1;
}

/* FMI loggers take a printf format: pass text through it unchanged by doubling every '%'. */
static void escape_percent(const char *text, char *out, size_t size) {
    size_t j = 0;
    for (size_t i = 0; text[i] != '\0' && j + 2 < size; i++) {
        if (text[i] == '%') out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
}

/* ------------------------------------------------------------------ the per-instance logger */
static void relay_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                         fmi2String message, ...) {
    Instance *self = (Instance *)env;
    char text[8192], escaped[16384];
    va_list ap;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    escape_percent(text, escaped, sizeof escaped);
    if (self->host.logger != NULL)
        self->host.logger(self->host.componentEnvironment, name, status, category, escaped);
}


/* ------------------------------------------------------------------ the fast path's CPython API */
#define LOADER_REGISTRY "uavcosim_loader_registry" /* base.py's name for it (register_with_loader) */
#define PY_FUNCTIONS(X)                                                                                       \
    X(int, PyGILState_Ensure, (void)) X(void, PyGILState_Release, (int))                                   \
    X(PyObj *, PyList_New, (long)) X(int, PyList_SetItem, (PyObj *, long, PyObj *))                        \
    X(PyObj *, PyList_GetItem, (PyObj *, long)) X(long, PyList_Size, (PyObj *))                            \
    X(int, PyList_SetSlice, (PyObj *, long, long, PyObj *))                                                  \
    X(PyObj *, PyLong_FromUnsignedLong, (unsigned long)) X(PyObj *, PyFloat_FromDouble, (double))          \
    X(double, PyFloat_AsDouble, (PyObj *)) X(PyObj *, PyObject_CallFunctionObjArgs, (PyObj *, ...))        \
    X(PyObj *, PyObject_GetAttrString, (PyObj *, const char *)) X(int, PyObject_IsTrue, (PyObj *))        \
    X(PyObj *, PyErr_Occurred, (void)) X(void, PyErr_Clear, (void)) X(void, Py_IncRef, (PyObj *))          \
    X(void, Py_DecRef, (PyObj *)) X(PyObj *, PyImport_AddModule, (const char *))                           \
    X(PyObj *, PyModule_GetDict, (PyObj *)) X(PyObj *, PyDict_GetItem, (PyObj *, PyObj *))                 \
    X(int, PyDict_DelItem, (PyObj *, PyObj *)) X(unsigned long, PyThread_get_thread_ident, (void))

static struct {
#define PYFIELD(ret, name, args) ret(*name) args;
    PY_FUNCTIONS(PYFIELD)
#undef PYFIELD
} P;
static int g_fast = -1; /* -1 not decided yet, 0 off, 1 on */

/* Resolve the CPython functions (the process has an interpreter by now); 1 if the fast path is on. */
static int fast_path_available(void) {
    pthread_mutex_lock(&g_lock);
    if (g_fast < 0) {
        const char *env = getenv("UAVCOSIM_LOADER_FAST");
        g_fast = !(env != NULL && strcmp(env, "0") == 0);
#define PYRESOLVE(ret, name, args)                                                                 \
        if (g_fast && (*(void **)&P.name = dlsym(RTLD_DEFAULT, #name)) == NULL) g_fast = 0;
        PY_FUNCTIONS(PYRESOLVE)
#undef PYRESOLVE
    }
    int on = g_fast;
    pthread_mutex_unlock(&g_lock);
    return on;
}

/* Take the Python instance base.py registered for this thread while pythonfmu constructed it
 * (removing the entry either way); keep its bound methods. Under the GIL. */
static void drop_methods(Instance *self);
static void take_registered(Instance *self) {
    PyObj *module = P.PyImport_AddModule(LOADER_REGISTRY); /* borrowed; created empty if missing */
    PyObj *dict = module != NULL ? P.PyModule_GetDict(module) : NULL;
    PyObj *key = dict != NULL ? P.PyLong_FromUnsignedLong(P.PyThread_get_thread_ident()) : NULL;
    PyObj *py = key != NULL ? P.PyDict_GetItem(dict, key) : NULL; /* borrowed */
    if (py != NULL) {
        P.Py_IncRef(py);
        P.PyDict_DelItem(dict, key);
        self->get_real = P.PyObject_GetAttrString(py, "get_real");
        self->set_real = P.PyObject_GetAttrString(py, "set_real");
        self->do_step = P.PyObject_GetAttrString(py, "do_step");
        self->queue = P.PyObject_GetAttrString(py, "log_queue");
        if (self->get_real == NULL || self->set_real == NULL || self->do_step == NULL || self->queue == NULL) {
            P.PyErr_Clear();
            drop_methods(self);
        }
        P.Py_DecRef(py);
    }
    if (key != NULL) P.Py_DecRef(key);
    if (P.PyErr_Occurred() != NULL) P.PyErr_Clear();
}

/* Release the kept methods (under the GIL). */
static void drop_methods(Instance *self) {
    PyObj **kept[] = {&self->get_real, &self->set_real, &self->do_step, &self->queue};
    for (size_t i = 0; i < sizeof kept / sizeof kept[0]; i++) {
        if (*kept[i] != NULL) P.Py_DecRef(*kept[i]);
        *kept[i] = NULL;
    }
}

static void take_python_instance(Instance *self) {
    if (!fast_path_available()) return;
    int gil = P.PyGILState_Ensure();
    drop_methods(self);
    take_registered(self);
    P.PyGILState_Release(gil);
}

/* The Python call queued messages (under the GIL): 1 if so. */
static int messages_pending(Instance *self) { return P.PyList_Size(self->queue) > 0; }

/* A fast call raised: forget it and what it queued (the call is made again through pythonfmu). */
static void forget_attempt(Instance *self) {
    P.PyErr_Clear();
    P.PyList_SetSlice(self->queue, 0, P.PyList_Size(self->queue), NULL);
}

/* A list of the value references as Python ints, or NULL. */
static PyObj *reference_list(const fmi2ValueReference vr[], size_t n) {
    PyObj *list = P.PyList_New((long)n);
    for (size_t i = 0; list != NULL && i < n; i++) {
        PyObj *item = P.PyLong_FromUnsignedLong(vr[i]);
        if (item == NULL || P.PyList_SetItem(list, (long)i, item) != 0) {
            P.Py_DecRef(list);
            list = NULL;
        }
    }
    return list;
}

/* The messages a fast call queued, relayed through pythonfmu (see the header). */
static void relay_pending(Instance *self) { W.GetReal(self->inner, NULL, 0, NULL); }

static fmi2Status fast_get_real(Instance *self, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    int gil = P.PyGILState_Ensure();
    PyObj *refs = reference_list(vr, n);
    PyObj *values = refs != NULL ? P.PyObject_CallFunctionObjArgs(self->get_real, refs, NULL) : NULL;
    if (refs != NULL) P.Py_DecRef(refs);
    int ok = values != NULL && P.PyList_Size(values) == (long)n;
    for (size_t i = 0; ok && i < n; i++) v[i] = P.PyFloat_AsDouble(P.PyList_GetItem(values, (long)i));
    ok = ok && P.PyErr_Occurred() == NULL;
    if (values != NULL) P.Py_DecRef(values);
    if (!ok) forget_attempt(self);
    int pending = ok && messages_pending(self);
    P.PyGILState_Release(gil);
    if (!ok) return W.GetReal(self->inner, vr, n, v);
    if (pending) relay_pending(self);
    return fmi2OK;
}

static fmi2Status fast_set_real(Instance *self, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    int gil = P.PyGILState_Ensure();
    PyObj *refs = reference_list(vr, n);
    PyObj *values = refs != NULL ? P.PyList_New((long)n) : NULL;
    for (size_t i = 0; values != NULL && i < n; i++) {
        PyObj *item = P.PyFloat_FromDouble(v[i]);
        if (item == NULL || P.PyList_SetItem(values, (long)i, item) != 0) {
            P.Py_DecRef(values);
            values = NULL;
        }
    }
    PyObj *result = values != NULL ? P.PyObject_CallFunctionObjArgs(self->set_real, refs, values, NULL) : NULL;
    if (refs != NULL) P.Py_DecRef(refs);
    if (values != NULL) P.Py_DecRef(values);
    int ok = result != NULL;
    if (ok) P.Py_DecRef(result);
    else forget_attempt(self);
    int pending = ok && messages_pending(self);
    P.PyGILState_Release(gil);
    if (!ok) return W.SetReal(self->inner, vr, n, v);
    if (pending) relay_pending(self);
    return fmi2OK;
}

static fmi2Status fast_do_step(Instance *self, fmi2Real t, fmi2Real h) {
    int gil = P.PyGILState_Ensure();
    PyObj *pt = P.PyFloat_FromDouble(t), *ph = P.PyFloat_FromDouble(h);
    PyObj *result = pt != NULL && ph != NULL ? P.PyObject_CallFunctionObjArgs(self->do_step, pt, ph, NULL) : NULL;
    if (pt != NULL) P.Py_DecRef(pt);
    if (ph != NULL) P.Py_DecRef(ph);
    int done = result != NULL ? P.PyObject_IsTrue(result) : -1;
    if (result != NULL) P.Py_DecRef(result);
    if (done < 0) forget_attempt(self);
    int pending = done >= 0 && messages_pending(self);
    P.PyGILState_Release(gil);
    if (pending) relay_pending(self);
    if (done < 0) {
        if (self->host.logger != NULL)
            self->host.logger(self->host.componentEnvironment, self->name, fmi2Fatal, "logStatusFatal",
                              "fmi2DoStep: the component's do_step raised (out of memory?)");
        return fmi2Fatal;
    }
    if (done) {
        self->last_successful_time = t + h;
        return fmi2OK;
    }
    self->last_successful_time = t; /* as pythonfmu's fmi2DoStep: the step's start */
    self->wants_to_terminate = 1;
    return fmi2Discard;
}

/* ------------------------------------------------------------------ FMI functions */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (functions == NULL) return NULL;
    if (ensure_loaded() != 0) {
        if (functions->logger != NULL) {
            char escaped[8192];
            escape_percent(g_problem, escaped, sizeof escaped);
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Error,
                              "logStatusError", escaped);
        }
        return NULL;
    }
    pthread_mutex_lock(&g_lock);
    int tell = g_origin[0] != '\0' && !g_origin_told && loggingOn && functions->logger != NULL;
    if (tell) g_origin_told = 1;
    pthread_mutex_unlock(&g_lock);
    if (tell) {
        char escaped[2 * sizeof g_origin];
        escape_percent(g_origin, escaped, sizeof escaped);
        functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2OK, "logAll", escaped);
    }
    Instance *self = (Instance *)calloc(1, sizeof *self);
    if (self == NULL) return NULL;
    self->host = *functions;
    self->relay = *functions;
    self->relay.logger = relay_logger;
    self->relay.componentEnvironment = self;
    snprintf(self->name, sizeof self->name, "%s", instanceName ? instanceName : "");
    self->last_successful_time = NAN; /* pythonfmu's initial value */
    self->inner = W.Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, &self->relay, visible, loggingOn);
    take_python_instance(self); /* also when it failed: the registry entry is removed */
    if (self->inner == NULL) {
        if (self->get_real != NULL) {
            int gil = P.PyGILState_Ensure();
            drop_methods(self);
            P.PyGILState_Release(gil);
        }
        free(self);
        return NULL;
    }
    return self;
}

void fmi2FreeInstance(fmi2Component c) {
    if (c == NULL) return;
    Instance *self = (Instance *)c;
    if (self->get_real != NULL) {
        int gil = P.PyGILState_Ensure();
        drop_methods(self);
        P.PyGILState_Release(gil);
    }
    W.FreeInstance(self->inner);
    free(self);
}

/* Every other function: the same call on pythonfmu's instance. */
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    return W.SetDebugLogging(INNER(c), on, n, cats);
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real start, fmi2Boolean stopDef,
                               fmi2Real stop) {
    return W.SetupExperiment(INNER(c), tolDef, tol, start, stopDef, stop);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return W.EnterInitializationMode(INNER(c)); }
/* In Initialization Mode our component answers get_real through an instance attribute that
 * computes its outputs first (base.py, _answer_in_initialisation); at exit that attribute is
 * removed. The fast path holds a bound method: take the instance's own get_real again here, or it
 * would keep calling the initialisation-mode one for the whole run. */
static void refresh_get_real(Instance *self) {
    int gil = P.PyGILState_Ensure();
    PyObj *py = P.PyObject_GetAttrString(self->set_real, "__self__");
    PyObj *fresh = py != NULL ? P.PyObject_GetAttrString(py, "get_real") : NULL;
    if (fresh != NULL) {
        P.Py_DecRef(self->get_real);
        self->get_real = fresh;
    } else {
        P.PyErr_Clear();
        drop_methods(self); /* cannot tell which getter is current: pythonfmu's path from here on */
    }
    if (py != NULL) P.Py_DecRef(py);
    P.PyGILState_Release(gil);
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *self = (Instance *)c;
    fmi2Status status = W.ExitInitializationMode(self->inner);
    if (self->get_real != NULL) refresh_get_real(self);
    return status;
}
fmi2Status fmi2Terminate(fmi2Component c) { return W.Terminate(INNER(c)); }
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *self = (Instance *)c;
    int had_fast_path = self->get_real != NULL;
    fmi2Status status = W.Reset(self->inner); /* pythonfmu constructs a new Python instance */
    if (had_fast_path) take_python_instance(self);
    return status;
}

#define GETSET(T, t)                                                                               \
    fmi2Status fmi2Get##T(fmi2Component c, const fmi2ValueReference vr[], size_t n, t v[]) {      \
        return W.Get##T(INNER(c), vr, n, v);                                                       \
    }                                                                                              \
    fmi2Status fmi2Set##T(fmi2Component c, const fmi2ValueReference vr[], size_t n, const t v[]) { \
        return W.Set##T(INNER(c), vr, n, v);                                                       \
    }
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *self = (Instance *)c;
    return self->get_real != NULL ? fast_get_real(self, vr, n, v) : W.GetReal(self->inner, vr, n, v);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *self = (Instance *)c;
    return self->get_real != NULL ? fast_set_real(self, vr, n, v) : W.SetReal(self->inner, vr, n, v);
}
GETSET(Integer, fmi2Integer)
GETSET(Boolean, fmi2Boolean)
GETSET(String, fmi2String)
#undef GETSET

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { return W.GetFMUstate(INNER(c), s); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { return W.SetFMUstate(INNER(c), s); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { return W.FreeFMUstate(INNER(c), s); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    return W.SerializedFMUstateSize(INNER(c), s, size);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte bytes[], size_t size) {
    return W.SerializeFMUstate(INNER(c), s, bytes, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *s) {
    return W.DeSerializeFMUstate(INNER(c), bytes, size, s);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    return W.GetDirectionalDerivative(INNER(c), u, nu, z, nz, dv, dz);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
    return W.SetRealInputDerivatives(INNER(c), vr, n, order, v);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
    return W.GetRealOutputDerivatives(INNER(c), vr, n, order, v);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *self = (Instance *)c;
    if (self->get_real != NULL) return fast_do_step(self, t, h);
    fmi2Status status = W.DoStep(self->inner, t, h, noSetFMUStatePriorToCurrentPoint);
    if (status == fmi2OK) self->last_successful_time = t + h;
    if (status == fmi2Discard) {
        self->last_successful_time = t;
        self->wants_to_terminate = 1;
    }
    return status;
}
fmi2Status fmi2CancelStep(fmi2Component c) { return W.CancelStep(INNER(c)); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) { return W.GetStatus(INNER(c), k, v); }
/* With a fast path, fmi2DoStep bypasses pythonfmu's record of the last step: answered here. */
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Instance *self = (Instance *)c;
    if (self->get_real != NULL && k == fmi2LastSuccessfulTime) {
        *v = self->last_successful_time;
        return fmi2OK;
    }
    return W.GetRealStatus(self->inner, k, v);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) {
    return W.GetIntegerStatus(INNER(c), k, v);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    Instance *self = (Instance *)c;
    if (self->get_real != NULL && k == fmi2Terminated) {
        *v = self->wants_to_terminate ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return W.GetBooleanStatus(self->inner, k, v);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) {
    return W.GetStringStatus(INNER(c), k, v);
}
