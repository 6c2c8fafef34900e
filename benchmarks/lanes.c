/* The C reference (ref.c) with trajectories in blocks of LANES (4: AVX2, 8:
 * AVX-512) and the RK4 step in GCC vector types, sin / cos from glibc's libmvec
 * (_ZGVdN4v_sin / _ZGVeN8v_sin ..., documented accuracy 4 ulp) instead of scalar libm.
 * The automaton (classify, next_mode, capture, control) runs per lane in scalar code, exactly as
 * in ref.c (blocks.h, shared with simd.c); exited lanes are masked (frozen), not refilled. Same input /
 * output / JSON as ref.c.
 * Build: cc -O3 -march=native [-fopenmp] -DLANES=4|8 lanes.c -lmvec -lm
 */
#ifndef LANES
#define LANES 4
#endif
#define REF_NO_MAIN
#include "ref.c"

#if LANES == 4
typedef double vd __attribute__((vector_size(32)));
extern vd _ZGVdN4v_sin(vd);
extern vd _ZGVdN4v_cos(vd);
#define VSIN _ZGVdN4v_sin
#define VCOS _ZGVdN4v_cos
#elif LANES == 8
typedef double vd __attribute__((vector_size(64)));
extern vd _ZGVeN8v_sin(vd);
extern vd _ZGVeN8v_cos(vd);
#define VSIN _ZGVeN8v_sin
#define VCOS _ZGVeN8v_cos
#else
#error "LANES must be 4 or 8"
#endif

static inline void rhs_v(vd q1, vd q2, vd p1, vd p2, vd alpha, double l1, double l2, double mu,
                         vd *f0, vd *f1, vd *f2, vd *f3) {
    vd s1 = VSIN(q1), c1 = VCOS(q1), s2 = VSIN(q2), c2 = VCOS(q2);
    vd sd = s1 * c2 - c1 * s2;
    vd cd = c1 * c2 + s1 * s2;
    vd den = mu - cd * cd;
    vd pp1 = p1 * p1, pp2 = p2 * p2;
    vd num1 = s2 * cd - mu * s1 - (l2 * pp2 + l1 * pp1 * cd) * sd + alpha * (c2 * cd - mu * c1);
    vd num2 = mu * (s1 * cd - s2) + (mu * l1 * pp1 + l2 * pp2 * cd) * sd + alpha * mu * (c1 * cd - c2);
    *f0 = p1;
    *f1 = p2;
    *f2 = num1 / (l1 * den);
    *f3 = num2 / (l2 * den);
}

/* one RK4 step of all lanes of X (SoA, X[j] = coordinate j of every lane), committed where act */
static void rk4_lanes(vd X[NS], vd U, const int *act, const double *params, double dt) {
    double l1 = params[0], l2 = params[1], mu = 1.0 + params[2] / params[3];
    double h2 = 0.5 * dt, h6 = dt / 6.0;
    vd q1 = X[0], q2 = X[1], p1 = X[2], p2 = X[3];
    vd a1, b1, e1, g1, a2, b2, e2, g2, a3, b3, e3, g3, a4, b4, e4, g4;
    rhs_v(q1, q2, p1, p2, U, l1, l2, mu, &a1, &b1, &e1, &g1);
    rhs_v(q1 + h2 * a1, q2 + h2 * b1, p1 + h2 * e1, p2 + h2 * g1, U, l1, l2, mu, &a2, &b2, &e2, &g2);
    rhs_v(q1 + h2 * a2, q2 + h2 * b2, p1 + h2 * e2, p2 + h2 * g2, U, l1, l2, mu, &a3, &b3, &e3, &g3);
    rhs_v(q1 + dt * a3, q2 + dt * b3, p1 + dt * e3, p2 + dt * g3, U, l1, l2, mu, &a4, &b4, &e4, &g4);
    vd n0 = q1 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    vd n1 = q2 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    vd n2 = p1 + h6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4);
    vd n3 = p2 + h6 * (g1 + 2.0 * g2 + 2.0 * g3 + g4);
    for (int l = 0; l < LANES; l++) {
        if (act[l]) {
            X[0][l] = n0[l];
            X[1][l] = n1[l];
            X[2][l] = n2[l];
            X[3][l] = n3[l];
        }
    }
}

#define BLOCK_STATE(name) vd name[NS]
#define BLOCK_CONTROLS(name) vd name
#define STEP_BLOCK(X, U, act, params, dt) rk4_lanes(X, U, act, params, dt)
#include "blocks.h"
