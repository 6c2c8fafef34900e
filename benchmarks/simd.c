/* Vectorized C bar of issue 13 part 3: ref.c's automaton with trajectories in blocks of LANES,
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

/* double_pendulum_rhs on scalars (same expression order as ref.c's rhs) */
static inline __attribute__((always_inline)) void rhs_s(double q1, double q2, double p1, double p2, double alpha,
                                                        double l1, double l2, double mu, double *f2, double *f3) {
    double s1 = sin(q1), c1 = cos(q1), s2 = sin(q2), c2 = cos(q2);
    double sd = s1 * c2 - c1 * s2;
    double cd = c1 * c2 + s1 * s2;
    double den = mu - cd * cd;
    double pp1 = p1 * p1, pp2 = p2 * p2;
    double num1 = s2 * cd - mu * s1 - (l2 * pp2 + l1 * pp1 * cd) * sd + alpha * (c2 * cd - mu * c1);
    double num2 = mu * (s1 * cd - s2) + (mu * l1 * pp1 + l2 * pp2 * cd) * sd + alpha * mu * (c1 * cd - c2);
    *f2 = num1 / (l1 * den);
    *f3 = num2 / (l2 * den);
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

/* a trajectory's end: its final state, outcome and number of steps into its output row */
static void finish(double *row, const double *x, int outcome, long step) {
    for (int j = 0; j < NS; j++) row[j] = x[j];
    row[NS + 1] = outcome;
    row[NS + 4] = step;
}

/* the block of points i0 .. i0 + m - 1: engine.integrate per lane, RK4 across lanes */
static void integrate_block(const Problem *P, long i0, int m, double *out) {
    const long W = NS + 5;
    double X[NS][LANES], U[LANES];
    int act[LANES];
    long mode[LANES], sw[LANES], since[LANES];
    for (int l = 0; l < LANES; l++) {
        long src = i0 + (l < m ? l : m - 1);
        for (int j = 0; j < NS; j++) X[j][l] = P->x0[src * NS + j];
        U[l] = 0.0;
        act[l] = l < m;
        sw[l] = 0;
        double x[NS], d[NS], h = 0.0, r2 = 0.0;
        for (int j = 0; j < NS; j++) x[j] = X[j][l];
        deviation(P, x, d);
        for (int j = 0; j < NS; j++) { h += P->normal[j] * d[j]; r2 += d[j] * d[j]; }
        mode[l] = initial_mode(P, h, r2);
        since[l] = mode[l] == P->K ? 0 : -1;
        if (l < m) {
            double *row = out + (i0 + l) * W;
            row[NS] = NAN;
            row[NS + 1] = BOUNDED;
        }
    }
    for (long step = 0;; step++) {
        int live = 0;
        for (int l = 0; l < m; l++) {
            if (!act[l]) continue;
            double *row = out + (i0 + l) * W;
            double x[NS], d[NS], h = 0.0, r2 = 0.0;
            for (int j = 0; j < NS; j++) x[j] = X[j][l];
            int status = classify_state(P, x);
            if (status >= 0) { finish(row, x, status, step); act[l] = 0; continue; }
            deviation(P, x, d);
            for (int j = 0; j < NS; j++) { h += P->normal[j] * d[j]; r2 += d[j] * d[j]; }
            mode[l] = next_mode(P, mode[l], h, r2, &sw[l]);
            if (mode[l] == P->K) {
                if (since[l] < 0) since[l] = step;
                int cap = P->hold_steps < 0 ? r2 < P->capture_r2 : step - since[l] >= P->hold_steps;
                if (cap) {
                    row[NS] = (P->hold_steps < 0 ? step : since[l]) * P->dt;
                    finish(row, x, CAPTURED, step);
                    act[l] = 0;
                    continue;
                }
            } else {
                since[l] = -1;
            }
            if (step >= P->n_steps) { finish(row, x, BOUNDED, step); act[l] = 0; continue; }
            U[l] = control_value(P, mode[l], x, d);
            live++;
        }
        if (!live) break;
        rk4_block(X, U, P->params, P->dt);
    }
    for (int l = 0; l < m; l++) {
        double *row = out + (i0 + l) * W;
        row[NS + 2] = mode[l];
        row[NS + 3] = sw[l];
    }
}

int main(int argc, char **argv) {
    if (argc < 3) { fprintf(stderr, "usage: %s IN OUT [REPEATS]\n", argv[0]); return 2; }
    int repeats = argc > 3 ? atoi(argv[3]) : 1;
    Problem P;
    read_input(argv[1], &P);
    const long N = P.N, W = NS + 5, nb = (N + LANES - 1) / LANES;
    double *out = malloc(sizeof(double) * N * W);
    int threads = 1;
#ifdef _OPENMP
    threads = omp_get_max_threads();
#endif
    double *wall = malloc(sizeof(double) * repeats), *cpu = malloc(sizeof(double) * repeats);
    for (int r = 0; r < repeats; r++) {
        double t0 = now();
        clock_t c0 = clock();
#pragma omp parallel for schedule(static)
        for (long b = 0; b < nb; b++) {
            long i0 = b * LANES;
            int m = (int)(N - i0 < LANES ? N - i0 : LANES);
            integrate_block(&P, i0, m, out);
        }
        wall[r] = now() - t0;
        cpu[r] = (double)(clock() - c0) / CLOCKS_PER_SEC;
    }
    printf("{\"threads\": %d, \"lanes\": %d, \"seconds\": [", threads, LANES);
    for (int r = 0; r < repeats; r++) printf("%s%.6f", r ? ", " : "", wall[r]);
    printf("], \"cpu\": [");
    for (int r = 0; r < repeats; r++) printf("%s%.6f", r ? ", " : "", cpu[r]);
    printf("]}\n");
    FILE *f = fopen(argv[2], "wb");
    if (!f || fwrite(out, sizeof(double), N * W, f) != (size_t)(N * W)) { perror(argv[2]); return 2; }
    fclose(f);
    return 0;
}
