/*
 * find_python: make a CPython (3.10 or newer) available to a pythonfmu binary
 * that is not linked to libpython, then load that binary.
 *
 * Part of the native loader that the build puts in front of pythonfmu's linux64
 * binary (see loader_fmi2.c, loader_fmi3.c and README.md, "Using the FMU in other
 * FMI tools").  Linux only.
 */
#ifndef FURUTA_FIND_PYTHON_H
#define FURUTA_FIND_PYTHON_H

#include <stddef.h>

/* Environment variable naming the libpython to load (a path or a soname). */
#define FURUTA_LIBPYTHON_ENV "FURUTA_FMU_LIBPYTHON"

/*
 * Make sure the process has a CPython whose C API symbols are global, set the
 * home of an interpreter that is not yet running to the standard library of
 * the libpython found, then dlopen the pythonfmu binary `backend_name` (a file
 * next to this loader) and return its handle.
 *
 * Thread-safe; the work is done once, a failure is retried on the next call.
 * On failure returns NULL and writes into `why` (at most `why_size` bytes) a
 * message that names every place looked at and how to point the FMU at a
 * Python.
 */
void *furuta_load_backend(const char *backend_name, char *why, size_t why_size);

/* Resolve `name` in the backend loaded by furuta_load_backend (NULL if absent). */
void *furuta_backend_symbol(void *backend, const char *name);

#endif
