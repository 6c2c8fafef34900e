/* LD_PRELOAD shim for benchmarks/run.py: counts calls of libm's sin, cos and sincos (numba's JIT
 * resolves these symbols in the process, so the shim sees the kernel's calls too) and writes
 * "sin cos sincos" to the file named by $COUNT_TRIG_OUT at exit. Build:
 *   cc -O2 -shared -fPIC -o count_trig.so count_trig.c -ldl */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

unsigned long n_sin, n_cos, n_sincos; /* exported: run.py reads them with ctypes */
static double (*real_sin)(double), (*real_cos)(double);
static void (*real_sincos)(double, double *, double *);

__attribute__((constructor)) static void init(void) {
    real_sin = (double (*)(double))dlsym(RTLD_NEXT, "sin");
    real_cos = (double (*)(double))dlsym(RTLD_NEXT, "cos");
    real_sincos = (void (*)(double, double *, double *))dlsym(RTLD_NEXT, "sincos");
}

__attribute__((destructor)) static void fini(void) {
    const char *path = getenv("COUNT_TRIG_OUT");
    if (!path) return;
    FILE *f = fopen(path, "w");
    if (!f) return;
    fprintf(f, "%lu %lu %lu\n", n_sin, n_cos, n_sincos);
    fclose(f);
}

double sin(double x) { __atomic_add_fetch(&n_sin, 1, __ATOMIC_RELAXED); return real_sin(x); }
double cos(double x) { __atomic_add_fetch(&n_cos, 1, __ATOMIC_RELAXED); return real_cos(x); }
void sincos(double x, double *s, double *c) {
    __atomic_add_fetch(&n_sincos, 1, __ATOMIC_RELAXED);
    real_sincos(x, s, c);
}
