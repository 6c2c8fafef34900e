/* The block driver shared by lanes.c and simd.c: ref.c's automaton (engine.integrate's, statement
 * by statement) run per lane in scalar code over a block of LANES trajectories, whose RK4 step the
 * including file provides. Before including, define BLOCK_STATE(name) and BLOCK_CONTROLS(name)
 * (declarations of the block's state X, indexed X[j][l] = coordinate j of lane l, and controls
 * U[l]) and STEP_BLOCK(X, U, act, params, dt) (one RK4 step of the lanes; act[l] says which are
 * still running: a lane that has ended may be left frozen or stepped on, its results were written
 * when it ended). An ended lane is not refilled (the benchmark's trajectories all run the whole
 * horizon). main: same input / output / JSON as ref.c's, plus "lanes".
 */
#ifndef LANES
#error "define LANES before including blocks.h"
#endif

/* a trajectory's end: its final state, outcome and number of steps into its output row */
static void finish(double *row, const double *x, int outcome, long step) {
    for (int j = 0; j < NS; j++) row[j] = x[j];
    row[NS + 1] = outcome;
    row[NS + 4] = step;
}

/* the block of points i0 .. i0 + m - 1: engine.integrate per lane, RK4 across lanes */
static void integrate_block(const Problem *P, long i0, int m, double *out) {
    const long W = NS + 5;
    BLOCK_STATE(X);
    BLOCK_CONTROLS(U);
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
        STEP_BLOCK(X, U, act, P->params, P->dt);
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
    int threads = thread_count();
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
    print_timings(threads, LANES, repeats, wall, cpu);
    if (write_all(argv[2], out, sizeof(double), (size_t)(N * W))) return 2;
    return 0;
}
