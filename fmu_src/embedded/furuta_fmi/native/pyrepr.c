/* Python's repr(float): see pyrepr.h. */
#include "pyrepr.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The p significant digits of |x| correctly rounded: mantissa m (p digits) and the
   decimal exponent e of its first digit (|x| ~ m * 10^(e - p + 1)). */
static void rounded_digits(double ax, int p, unsigned long long *m, int *e)
{
    char buf[40];
    char *exp_part;
    unsigned long long v = 0;
    const char *c;
    snprintf(buf, sizeof buf, "%.*e", p - 1, ax);
    exp_part = strchr(buf, 'e');
    *e = atoi(exp_part + 1);
    for (c = buf; c < exp_part; ++c)
        if (*c >= '0' && *c <= '9')
            v = v * 10u + (unsigned long long)(*c - '0');
    *m = v;
}

/* Does m * 10^scale read back as ax? */
static int reads_back(unsigned long long m, int scale, double ax)
{
    char buf[48];
    snprintf(buf, sizeof buf, "%llue%d", m, scale);
    return strtod(buf, NULL) == ax;
}

/* The shortest digits of ax > 0 (finite): digits[] (no trailing zeros) and decpt,
   ax = 0.d1d2... * 10^decpt. */
static void shortest(double ax, char digits[20], int *decpt)
{
    unsigned long long m = 0, best = 0;
    int p, e = 0, scale = 0, n;
    char tmp[24];
    for (p = 1; p <= 17; ++p) {
        rounded_digits(ax, p, &m, &e);
        scale = e - p + 1;
        if (reads_back(m, scale, ax)) {
            best = m;
            break;
        }
        /* At a power of two the interval of values that read back is lopsided: the
           nearest p-digit string may miss it while its neighbour hits it. */
        if (p < 17 && m > 1 && reads_back(m + 1u, scale, ax)) {
            best = m + 1u;
            break;
        }
        if (p < 17 && m > 1 && reads_back(m - 1u, scale, ax)) {
            best = m - 1u;
            break;
        }
    }
    if (p > 17) {          /* not reached: 17 digits always read back */
        rounded_digits(ax, 17, &m, &e);
        best = m;
        scale = e - 16;
    }
    while (best % 10u == 0u && best != 0u) {
        best /= 10u;
        ++scale;
    }
    n = snprintf(tmp, sizeof tmp, "%llu", best);
    memcpy(digits, tmp, (size_t)n + 1u);
    *decpt = n + scale;
}

char *pyrepr(double x, char buf[PYREPR_SIZE])
{
    char digits[20];
    int decpt, n, i;
    char *out = buf;
    if (isnan(x)) {
        strcpy(buf, "nan");
        return buf;
    }
    if (signbit(x))
        *out++ = '-';
    if (isinf(x)) {
        strcpy(out, "inf");
        return buf;
    }
    if (x == 0.0) {
        strcpy(out, "0.0");
        return buf;
    }
    shortest(fabs(x), digits, &decpt);
    n = (int)strlen(digits);
    if (decpt > -4 && decpt <= 16) {
        if (decpt <= 0) {
            *out++ = '0';
            *out++ = '.';
            for (i = 0; i < -decpt; ++i)
                *out++ = '0';
            memcpy(out, digits, (size_t)n);
            out += n;
        } else if (decpt >= n) {
            memcpy(out, digits, (size_t)n);
            out += n;
            for (i = n; i < decpt; ++i)
                *out++ = '0';
            *out++ = '.';
            *out++ = '0';
        } else {
            memcpy(out, digits, (size_t)decpt);
            out += decpt;
            *out++ = '.';
            memcpy(out, digits + decpt, (size_t)(n - decpt));
            out += n - decpt;
        }
        *out = '\0';
    } else {
        int exponent = decpt - 1;
        *out++ = digits[0];
        if (n > 1) {
            *out++ = '.';
            memcpy(out, digits + 1, (size_t)(n - 1));
            out += n - 1;
        }
        *out++ = 'e';
        *out++ = exponent < 0 ? '-' : '+';
        if (exponent < 0)
            exponent = -exponent;           /* |exponent| <= 324 */
        if (exponent >= 100)
            *out++ = (char)('0' + exponent / 100);
        *out++ = (char)('0' + exponent / 10 % 10);
        *out++ = (char)('0' + exponent % 10);
        *out = '\0';
    }
    return buf;
}
