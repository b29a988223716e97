/*
 * Python's repr(float) in C, so that the native edition's messages are the
 * pythonfmu editions' character for character.
 *
 * The shortest decimal digits that read back as the same double (as Python's
 * float_repr_style 'short', David Gay's mode 0: the nearest such string when
 * several have the same length), written as Python writes them: fixed notation
 * when -4 < decpt <= 16, with ".0" for an integral value (0.0001, 1e+16 ->
 * "1e+16", 1234567890123456.0), else an exponent with at least two digits and
 * no ".0" ("1e-05", "1.5e+16", "5e-324"); "inf", "-inf", "nan", "-0.0".
 */
#ifndef FURUTA_NATIVE_PYREPR_H
#define FURUTA_NATIVE_PYREPR_H

#include <stddef.h>

/* Enough for every double: "-1.2345678901234567e-308" and "-0.00012345678901234567". */
#define PYREPR_SIZE 32

/* Write repr(x) into buf (PYREPR_SIZE bytes); return buf. */
char *pyrepr(double x, char buf[PYREPR_SIZE]);

#endif
