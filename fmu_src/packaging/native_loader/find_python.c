/*
 * find_python: find and load a CPython for a pythonfmu binary (Linux).
 *
 * pythonfmu's linux64 binary is not linked to libpython: it expects the C API
 * symbols of CPython to be global in the process already, as they are in a
 * Python host.  A native host (a C or C++ FMI tool) has none, and an interpreter
 * that pythonfmu starts takes its standard library from the first `python3` on
 * PATH.  This file does, once, what a user would otherwise do by hand:
 *
 *  1. A CPython already in the process is used as it is, whether a shared
 *     libpython or a statically linked interpreter (its symbols come from the
 *     executable).  A libpython loaded with RTLD_LOCAL is made global.  A second
 *     interpreter is never loaded into a process that has one.
 *  2. Otherwise the first of these that is a CPython 3.10 or newer is loaded
 *     with RTLD_GLOBAL: the file named by $FURUTA_FMU_LIBPYTHON (when set, it is
 *     the only candidate: an explicit choice is not second-guessed); the
 *     libpython of the interpreter that built the FMU (FURUTA_BUILD_LIBPYTHON,
 *     recorded at build time); the sonames libpython3.13.so.1.0 down to
 *     libpython3.10.so.1.0 through the dynamic loader's search.
 *  3. If that interpreter is not yet running, its home is set (Py_SetPythonHome,
 *     which takes precedence over $PYTHONHOME) to the installation the library
 *     belongs to, so PATH and PYTHONHOME cannot give it another version's
 *     standard library.
 *  4. The pythonfmu binary, a file next to this loader, is dlopen'ed with
 *     RTLD_LOCAL; its Python symbols resolve to the interpreter above.
 *
 * Only the stable-ABI functions Py_GetVersion, Py_IsInitialized,
 * Py_SetPythonHome, Py_SetProgramName and Py_DecodeLocale are called, none of
 * which needs the GIL or a running interpreter.
 */
#define _GNU_SOURCE
#include "find_python.h"

#include <dlfcn.h>
#include <limits.h>
#include <link.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <wchar.h>

#ifndef FURUTA_BUILD_LIBPYTHON
#define FURUTA_BUILD_LIBPYTHON ""
#endif
#ifndef FURUTA_BUILD_PYTHONHOME
#define FURUTA_BUILD_PYTHONHOME ""
#endif

enum { MIN_MINOR = 10 };  /* Python 3.10 or newer: the embedded code needs it */

static const char *const SONAMES[] = {
    "libpython3.13.so.1.0", "libpython3.12.so.1.0", "libpython3.11.so.1.0",
    "libpython3.10.so.1.0",
};

typedef int (*is_initialized_fn)(void);
typedef const char *(*version_fn)(void);
typedef void (*set_wstring_fn)(const wchar_t *);
typedef wchar_t *(*decode_locale_fn)(const char *, size_t *);

/* The message written on failure: every place looked at, in order. */
typedef struct {
    char *text;
    size_t size;
    size_t used;
} Report;

static void report(Report *r, const char *format, ...)
{
    if (r->used + 1 >= r->size) return;
    va_list ap;
    va_start(ap, format);
    int n = vsnprintf(r->text + r->used, r->size - r->used, format, ap);
    va_end(ap);
    if (n > 0) r->used += (size_t)n < r->size - r->used ? (size_t)n : r->size - r->used - 1;
}

static pthread_mutex_t load_lock = PTHREAD_MUTEX_INITIALIZER;
static void *backend_handle;

/* access(), not stat(): stat's glibc version (2.33) would be newer than pythonfmu's needs. */
static int file_exists(const char *path) { return access(path, R_OK) == 0; }

/* Minor version of a CPython 3 from Py_GetVersion() ("3.11.7 (main, ..."), -1 if not 3.x. */
static int python3_minor(version_fn version)
{
    int major = 0, minor = -1;
    const char *text = version();
    if (!text || sscanf(text, "%d.%d", &major, &minor) != 2 || major != 3) return -1;
    return minor;
}

/* --- 1. a CPython already in the process --------------------------------- */

typedef struct {
    char name[PATH_MAX];
} LoadedPython;

/* dl_iterate_phdr callback: the first loaded object named libpython3.<minor>.so... */
static int find_loaded_libpython(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    const char *path = info->dlpi_name;
    if (!path || !*path) return 0;
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    if (strncmp(base, "libpython3.", 11) != 0 || base[11] < '0' || base[11] > '9') return 0;
    LoadedPython *found = data;
    snprintf(found->name, sizeof found->name, "%s", path);
    return 1;
}

/* The Python symbols global in the process, or NULL.  *where names their origin. */
static void *python_in_process(char *where, size_t where_size)
{
    void *symbol = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (!symbol) {
        /* A libpython loaded with RTLD_LOCAL (by a plugin of the host, say):
           promote it instead of loading a second interpreter. */
        LoadedPython found = {{0}};
        if (dl_iterate_phdr(find_loaded_libpython, &found) &&
            dlopen(found.name, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL)) {
            symbol = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
        }
    }
    if (!symbol) return NULL;
    Dl_info info;
    const char *origin = dladdr(symbol, &info) && info.dli_fname && *info.dli_fname
                             ? info.dli_fname : "the host executable";
    snprintf(where, where_size, "%s", origin);
    return symbol;
}

/* --- 2. a libpython to load ---------------------------------------------- */

/* dlopen `name` if it is a CPython 3.10+; 1 on success, else 0 with the reason reported. */
static int load_libpython(const char *label, const char *name, Report *r)
{
    void *handle = dlopen(name, RTLD_NOW | RTLD_LOCAL);  /* checked before it goes global */
    if (!handle) {
        const char *error = dlerror();
        report(r, "\n  %s %s: %s", label, name, error ? error : "cannot be loaded");
        return 0;
    }
    version_fn version = (version_fn)dlsym(handle, "Py_GetVersion");
    if (!version || !dlsym(handle, "Py_IsInitialized")) {
        report(r, "\n  %s %s: not a CPython library (no Py_GetVersion)", label, name);
        dlclose(handle);
        return 0;
    }
    int minor = python3_minor(version);
    if (minor < MIN_MINOR) {
        const char *text = version();
        report(r, "\n  %s %s: Python %.*s is too old (3.10 or newer needed)", label, name,
               (int)strcspn(text, " "), text);
        dlclose(handle);
        return 0;
    }
    if (!dlopen(name, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL)) {
        const char *error = dlerror();
        report(r, "\n  %s %s: cannot be made global: %s", label, name, error ? error : "?");
        dlclose(handle);
        return 0;
    }
    return 1;  /* both references are kept: the interpreter is never unloaded */
}

/* --- 3. the home of an interpreter that is not running yet ----------------- */

/* The installation prefix of `library` (a libpython3.<minor>): the nearest
   folder above it that holds lib/python3.<minor>/os.py.  0 if none. */
static int python_home(const char *library, int minor, char *home, size_t home_size)
{
    char path[PATH_MAX];
    if (!realpath(library, path)) return 0;  /* /lib -> /usr/lib on merged-/usr systems */
    const char *recorded = FURUTA_BUILD_LIBPYTHON;
    char recorded_path[PATH_MAX];
    char probe[PATH_MAX + 64];
    if (*recorded && *FURUTA_BUILD_PYTHONHOME && realpath(recorded, recorded_path) &&
        strcmp(recorded_path, path) == 0) {
        snprintf(probe, sizeof probe, "%s/lib/python3.%d/os.py", FURUTA_BUILD_PYTHONHOME, minor);
        if (file_exists(probe)) {
            snprintf(home, home_size, "%s", FURUTA_BUILD_PYTHONHOME);
            return 1;
        }
    }
    for (int level = 0; level < 4; ++level) {
        char *slash = strrchr(path, '/');
        if (!slash) return 0;
        *slash = '\0';  /* path is now the folder one level up */
        snprintf(probe, sizeof probe, "%s/lib/python3.%d/os.py", *path ? path : "", minor);
        if (file_exists(probe)) {
            snprintf(home, home_size, "%s", *path ? path : "/");
            return 1;
        }
    }
    return 0;
}

static wchar_t *to_wide(void *python, const char *text)
{
    decode_locale_fn decode = (decode_locale_fn)dlsym(python, "Py_DecodeLocale");
    if (decode) return decode(text, NULL);  /* owned by the interpreter's allocator; kept */
    size_t n = mbstowcs(NULL, text, 0);
    if (n == (size_t)-1) return NULL;
    wchar_t *wide = calloc(n + 1, sizeof *wide);
    if (wide) mbstowcs(wide, text, n + 1);
    return wide;
}

/* Point the interpreter that pythonfmu will start at its own standard library. */
static int set_home(Report *r)
{
    version_fn version = (version_fn)dlsym(RTLD_DEFAULT, "Py_GetVersion");
    is_initialized_fn initialized = (is_initialized_fn)dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    if (!version || !initialized) {
        report(r, "\n  the CPython in the process lacks Py_GetVersion/Py_IsInitialized");
        return 0;
    }
    int minor = python3_minor(version);
    if (minor < MIN_MINOR) {
        const char *text = version();
        report(r, "\n  the process already runs Python %.*s, too old for this FMU "
                  "(3.10 or newer needed; a second interpreter cannot be loaded "
                  "into a process that has one)", (int)strcspn(text, " "), text);
        return 0;
    }
    if (initialized()) return 1;  /* a running interpreter is used as it is */

    Dl_info info;
    if (!dladdr((void *)version, &info) || !info.dli_fname || !*info.dli_fname) return 1;
    char home[PATH_MAX];
    if (!python_home(info.dli_fname, minor, home, sizeof home)) {
        report(r, "\n  %s: no standard library found above it (lib/python3.%d/os.py); "
                  "it cannot start an interpreter", info.dli_fname, minor);
        return 0;
    }
    static wchar_t *home_w, *program_w;  /* must outlive the interpreter */
    set_wstring_fn set_python_home = (set_wstring_fn)dlsym(RTLD_DEFAULT, "Py_SetPythonHome");
    set_wstring_fn set_program_name = (set_wstring_fn)dlsym(RTLD_DEFAULT, "Py_SetProgramName");
    if (!set_python_home || !(home_w = to_wide(RTLD_DEFAULT, home))) {
        report(r, "\n  %s: cannot set the interpreter's home to %s", info.dli_fname, home);
        return 0;
    }
    set_python_home(home_w);
    /* sys.executable: the installation's own interpreter, not PATH's python3. */
    char program[PATH_MAX + 32];
    snprintf(program, sizeof program, "%s/bin/python3.%d", home, minor);
    if (set_program_name && file_exists(program) && (program_w = to_wide(RTLD_DEFAULT, program)))
        set_program_name(program_w);
    return 1;
}

static int find_python(Report *r)
{
    char where[PATH_MAX];
    if (python_in_process(where, sizeof where)) {
        if (set_home(r)) return 1;
        report(r, "\n  (CPython found in the process: %s)", where);
        return 0;
    }
    report(r, "\n  in the process: no CPython");
    const char *chosen = getenv(FURUTA_LIBPYTHON_ENV);
    if (chosen && *chosen) {
        if (load_libpython("$" FURUTA_LIBPYTHON_ENV " =", chosen, r)) return set_home(r);
        return 0;  /* an explicit choice is not replaced by a guess */
    }
    report(r, "\n  $" FURUTA_LIBPYTHON_ENV ": not set");
    if (*FURUTA_BUILD_LIBPYTHON) {
        if (load_libpython("the build's libpython", FURUTA_BUILD_LIBPYTHON, r))
            return set_home(r);
    } else {
        report(r, "\n  the build's libpython: none recorded (built by a static CPython)");
    }
    for (size_t i = 0; i < sizeof SONAMES / sizeof *SONAMES; ++i) {
        if (load_libpython("soname", SONAMES[i], r)) return set_home(r);
    }
    return 0;
}

/* --- 4. the pythonfmu binary --------------------------------------------- */

static void *open_backend(const char *backend_name, Report *r)
{
    Dl_info info;
    if (!dladdr((void *)&furuta_load_backend, &info) || !info.dli_fname) {
        report(r, "\n  cannot locate the FMU's own binary folder");
        return NULL;
    }
    char path[PATH_MAX];
    const char *slash = strrchr(info.dli_fname, '/');
    int folder = slash ? (int)(slash - info.dli_fname) : 0;
    snprintf(path, sizeof path, "%.*s%s%s", folder, info.dli_fname, slash ? "/" : "",
             backend_name);
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        const char *error = dlerror();
        report(r, "\n  pythonfmu binary %s: %s", path, error ? error : "cannot be loaded");
    }
    return handle;
}

/* --- 5. the interpreter's end ------------------------------------------------ */

typedef void finalize_fn(void);
static finalize_fn *backend_finalize;

static void finalize_backend_at_exit(void)
{
    backend_finalize();
}

/*
 * pythonfmu (0.7, and pythonfmu3 0.3) keeps its interpreter state in a static
 * std::shared_ptr and resets it again from an ELF destructor,
 * finalizePythonInterpreter(), which runs after that shared_ptr's own static
 * destructor: the state is released twice.  A double free at exit, which glibc
 * reports as "free(): corrupted unsorted chunks" when the memory was reused
 * in between (seen after scipy was imported on the thread that instantiated the
 * FMU, and at the end of Dask workers).  Calling finalizePythonInterpreter()
 * from an exit handler registered after the binary was loaded runs it before
 * the static destructors (exit handlers run in reverse order): the state is
 * released once, the later resets find it empty.  The loader pins itself in
 * memory so that its handler runs at exit, not when a host unloads it.
 */
static void finalize_once_at_exit(void *backend)
{
    backend_finalize = (finalize_fn *)dlsym(backend, "finalizePythonInterpreter");
    if (!backend_finalize) return;
    Dl_info info;
    if (!dladdr((void *)&finalize_once_at_exit, &info) || !info.dli_fname ||
        !dlopen(info.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE))
        return;  /* not pinned: a handler in unmapped code would crash the exit */
    atexit(finalize_backend_at_exit);
}

void *furuta_load_backend(const char *backend_name, char *why, size_t why_size)
{
    pthread_mutex_lock(&load_lock);
    void *handle = backend_handle;
    if (!handle) {
        Report r = {why, why_size, 0};
        if (why_size) why[0] = '\0';
        report(&r, "no usable Python for this FMU (CPython 3.10 or newer, shared library). "
                   "Looked at:");
        if (!find_python(&r)) {
            report(&r, "\nInstall a shared CPython 3.10 or newer (Debian/Ubuntu: package "
                       "libpython3.11; pyenv: PYTHON_CONFIGURE_OPTS=--enable-shared), or set "
                       FURUTA_LIBPYTHON_ENV " to the path of its libpython3.X.so.1.0.");
        } else {
            r.used = 0;  /* Python is there: only the binary itself can be the problem */
            report(&r, "cannot load the FMU's pythonfmu binary:");
            if ((handle = open_backend(backend_name, &r)) != NULL) {
                backend_handle = handle;
                finalize_once_at_exit(handle);
            }
        }
    }
    pthread_mutex_unlock(&load_lock);
    return handle;
}

void *furuta_backend_symbol(void *backend, const char *name)
{
    return backend ? dlsym(backend, name) : NULL;
}
