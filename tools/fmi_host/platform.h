/*
 * What differs between the operating systems for an FMU importer, in one place:
 * loading the binary (dlopen / LoadLibrary), absolute paths (realpath / _fullpath),
 * the path separator, and the FMU's binaries folder and file suffix.
 *
 * Include it first (it sets _DEFAULT_SOURCE for realpath on glibc).
 *
 * Binaries folder: chosen at compile time from the target's macros
 *   FMI 2.0  linux64, linux32, aarch64-linux (not in the 2.0 standard; fmpy's name),
 *            win64, win32, darwin64
 *   FMI 3.0  x86_64-linux, x86-linux, aarch64-linux, x86_64-windows, x86-windows,
 *            aarch64-windows, x86_64-darwin, aarch64-darwin
 * and overridden by a host's --platform DIR, else by the environment variable
 * FMI_HOST_PLATFORM (see host_platform()).  The suffix (.so, .dll, .dylib) is the
 * operating system's: a host can only load its own system's libraries.
 */

#ifndef FURUTA_PLATFORM_H
#define FURUTA_PLATFORM_H

#if !defined(_WIN32) && !defined(_DEFAULT_SOURCE)
#define _DEFAULT_SOURCE /* realpath */
#endif

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#define WIN32_LEAN_AND_MEAN
#include <fcntl.h>
#include <io.h>
#include <windows.h>

typedef HMODULE host_lib;
#define HOST_SEP "\\"
#define HOST_LIB_SUFFIX ".dll"
#define HOST_PATH_MAX 4096

#if defined(_M_ARM64) || defined(__aarch64__)
#define HOST_FMI2_PLATFORM "win64"
#define HOST_FMI3_PLATFORM "aarch64-windows"
#elif defined(_WIN64)
#define HOST_FMI2_PLATFORM "win64"
#define HOST_FMI3_PLATFORM "x86_64-windows"
#else
#define HOST_FMI2_PLATFORM "win32"
#define HOST_FMI3_PLATFORM "x86-windows"
#endif

/* LOAD_WITH_ALTERED_SEARCH_PATH: the DLLs the binary depends on are looked for in
 * its own folder first, as dlopen does with an $ORIGIN rpath. */
static inline host_lib host_dlopen(const char *path)
{
    return LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
}

static inline void *host_dlsym(host_lib lib, const char *name)
{
    FARPROC f = GetProcAddress(lib, name);
    void *p;
    memcpy(&p, &f, sizeof p); /* a function pointer as void *, as dlsym gives it */
    return p;
}

static inline void host_dlclose(host_lib lib) { FreeLibrary(lib); }

/* The reason of the last failed host_dlopen / host_dlsym, as dlerror(). */
static inline const char *host_dlerror(void)
{
    static char text[600];
    DWORD code = GetLastError();
    int n = snprintf(text, sizeof text, "Windows error %lu: ", (unsigned long)code);
    size_t len;
    if (!FormatMessageA(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code,
                        0, text + n, (DWORD)(sizeof text - (size_t)n), NULL))
        snprintf(text + n, sizeof text - (size_t)n, "(no message)");
    len = strlen(text);
    while (len && (text[len - 1] == '\n' || text[len - 1] == '\r' || text[len - 1] == ' '))
        text[--len] = '\0';
    return text;
}

/* After ERROR_MOD_NOT_FOUND on an existing file: the DLLs it imports that cannot be
 * loaded, in out ("python3.dll, ..."); the image is mapped without resolving its
 * imports and its import directory walked.  Empty if none is found missing. */
static inline void host_missing_imports(const char *path, char *out, size_t n)
{
    HMODULE image = LoadLibraryExA(path, NULL, DONT_RESOLVE_DLL_REFERENCES);
    const unsigned char *base = (const unsigned char *)image;
    const IMAGE_NT_HEADERS *nt;
    const IMAGE_DATA_DIRECTORY *dir;
    const IMAGE_IMPORT_DESCRIPTOR *d;
    size_t k = 0;
    out[0] = '\0';
    if (!image) return;
    nt = (const IMAGE_NT_HEADERS *)(base + ((const IMAGE_DOS_HEADER *)base)->e_lfanew);
    dir = &nt->OptionalHeader.DataDirectory[IMAGE_DIRECTORY_ENTRY_IMPORT];
    for (d = (const IMAGE_IMPORT_DESCRIPTOR *)(base + dir->VirtualAddress);
         dir->VirtualAddress && d->Name; d++) {
        const char *name = (const char *)(base + d->Name);
        HMODULE dep = LoadLibraryExA(name, NULL, DONT_RESOLVE_DLL_REFERENCES);
        if (dep) {
            FreeLibrary(dep);
        } else if (k + strlen(name) + 3 < n) {
            k += (size_t)snprintf(out + k, n - k, "%s%s", k ? ", " : "", name);
        }
    }
    FreeLibrary(image);
}

/* The absolute path of an existing file or folder; -1 (errno set) if there is none. */
static inline int host_fullpath(const char *path, char *out, size_t n)
{
    if (!_fullpath(out, path, n)) {
        errno = ENAMETOOLONG;
        return -1;
    }
    if (GetFileAttributesA(out) == INVALID_FILE_ATTRIBUTES) {
        errno = ENOENT;
        return -1;
    }
    return 0;
}

/* stdout without "\n" -> "\r\n": the CSV is byte for byte that of the other systems. */
static inline void host_binary_stdout(void) { _setmode(_fileno(stdout), _O_BINARY); }

#else /* POSIX */
#include <dlfcn.h>
#include <limits.h>

typedef void *host_lib;
#define HOST_SEP "/"
#define HOST_PATH_MAX PATH_MAX

#if defined(__APPLE__)
#define HOST_LIB_SUFFIX ".dylib"
#define HOST_FMI2_PLATFORM "darwin64"
#if defined(__aarch64__) || defined(__arm64__)
#define HOST_FMI3_PLATFORM "aarch64-darwin"
#else
#define HOST_FMI3_PLATFORM "x86_64-darwin"
#endif
#elif defined(__linux__)
#define HOST_LIB_SUFFIX ".so"
#if defined(__x86_64__)
#define HOST_FMI2_PLATFORM "linux64"
#define HOST_FMI3_PLATFORM "x86_64-linux"
#elif defined(__aarch64__)
#define HOST_FMI2_PLATFORM "aarch64-linux"
#define HOST_FMI3_PLATFORM "aarch64-linux"
#elif defined(__i386__)
#define HOST_FMI2_PLATFORM "linux32"
#define HOST_FMI3_PLATFORM "x86-linux"
#else
#error "unknown Linux architecture: add its FMI platform folder names to platform.h"
#endif
#else
#error "unknown operating system: add its FMI platform folder names to platform.h"
#endif

/* RTLD_NOW: an unresolved symbol is reported when loading, not as a crash mid-run. */
static inline host_lib host_dlopen(const char *path)
{
    return dlopen(path, RTLD_NOW | RTLD_LOCAL);
}
static inline void *host_dlsym(host_lib lib, const char *name) { return dlsym(lib, name); }
static inline void host_dlclose(host_lib lib) { dlclose(lib); }

static inline const char *host_dlerror(void)
{
    const char *why = dlerror();
    return why ? why : "(no reason given)";
}

static inline int host_fullpath(const char *path, char *out, size_t n)
{
    char buf[PATH_MAX];
    if (!realpath(path, buf)) return -1;
    if (strlen(buf) >= n) {
        errno = ENAMETOOLONG;
        return -1;
    }
    strcpy(out, buf);
    return 0;
}

static inline void host_missing_imports(const char *path, char *out, size_t n)
{
    (void)path;
    if (n) out[0] = '\0'; /* dlerror() names the missing library itself */
}

static inline void host_binary_stdout(void) {}
#endif

/* Is path an existing file (not a folder)? */
static inline int host_is_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f) fclose(f);
    return f != NULL;
}

/* The binaries subfolder to load from: option (--platform DIR) if given, else
 * $FMI_HOST_PLATFORM if set and not empty, else the compiled-in default. */
static inline const char *host_platform(const char *option, const char *compiled_in)
{
    const char *env = getenv("FMI_HOST_PLATFORM");
    if (option) return option;
    if (env && *env) return env;
    return compiled_in;
}

#endif
