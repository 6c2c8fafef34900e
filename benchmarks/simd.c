/* The vectorized C bar: ref.c's automaton with trajectories in blocks of LANES,
 * the RK4 step of a block written as one `#pragma omp simd` loop over its lanes, and sin / cos
 * from glibc's libmvec, which GCC calls for the vectorized loop (_ZGVeN8v_sin, _ZGVdN4v_cos, ...)
 * because of -ffast-math (glibc declares its vector variants only under __FAST_MATH__). This is
 * what a C programmer gets from "OpenMP SIMD + fast math": the fastest C we could write without
 * intrinsics. The automaton (classify, next_mode, capture, control) runs per lane in scalar code,
 * as in ref.c and lanes.c; an exited lane is not refilled (the benchmark's trajectories all run
 * the whole horizon). -ffast-math lets the compiler assume no NaN, so
 * classify_state's isfinite test may be folded away: fine for this workload, which never goes
 * non-finite (run.py checks), and the reason hybridstab itself never uses fast math.
 * Build: cc -O3 -march=native -ffast-math -fopenmp-simd [-fopenmp] -DLANES=8 simd.c -lmvec -lm
 * Same input / output / JSON as ref.c.
 */
#ifndef LANES
#define LANES 8
#endif
#define REF_NO_MAIN
#include "ref.c"

/* double_pendulum_rhs's accelerations on scalars, sin / cos from libm (libmvec in the vector loop) */
static inline __attribute__((always_inline)) void rhs_s(double q1, double q2, double p1, double p2, double alpha,
                                                        double l1, double l2, double mu, double *f2, double *f3) {
    accelerations(sin(q1), cos(q1), sin(q2), cos(q2), p1, p2, alpha, l1, l2, mu, f2, f3);
}

/* one RK4 step of every lane of X (SoA: X[j][l] = coordinate j of lane l); a lane whose trajectory
 * has ended keeps being stepped (its final state was written out when it ended): a masked store
 * here would stop GCC from vectorizing the loop */
static void rk4_block(double X[NS][LANES], const double *U, const double *params, double dt) {
    const double l1 = params[0], l2 = params[1], mu = 1.0 + params[2] / params[3];
    const double h2 = 0.5 * dt, h6 = dt / 6.0;
#pragma omp simd
    for (int l = 0; l < LANES; l++) {
        double q1 = X[0][l], q2 = X[1][l], p1 = X[2][l], p2 = X[3][l], u = U[l];
        double e1, g1, e2, g2, e3, g3, e4, g4;
        double a1 = p1, b1 = p2;
        rhs_s(q1, q2, p1, p2, u, l1, l2, mu, &e1, &g1);
        double a2 = p1 + h2 * e1, b2 = p2 + h2 * g1;
        rhs_s(q1 + h2 * a1, q2 + h2 * b1, a2, b2, u, l1, l2, mu, &e2, &g2);
        double a3 = p1 + h2 * e2, b3 = p2 + h2 * g2;
        rhs_s(q1 + h2 * a2, q2 + h2 * b2, a3, b3, u, l1, l2, mu, &e3, &g3);
        double a4 = p1 + dt * e3, b4 = p2 + dt * g3;
        rhs_s(q1 + dt * a3, q2 + dt * b3, a4, b4, u, l1, l2, mu, &e4, &g4);
        double n0 = q1 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        double n1 = q2 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
        double n2 = p1 + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4);
        double n3 = p2 + h6 * (g1 + 2.0 * g2 + 2.0 * g3 + g4);
        X[0][l] = n0;
        X[1][l] = n1;
        X[2][l] = n2;
        X[3][l] = n3;
    }
}

#define BLOCK_STATE(name) double name[NS][LANES]
#define BLOCK_CONTROLS(name) double name[LANES]
#define STEP_BLOCK(X, U, act, params, dt) rk4_block(X, U, params, dt)
#include "blocks.h"
