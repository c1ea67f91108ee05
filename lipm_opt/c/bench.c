/* Benchmark of the generated planner: ./zw_bench [samples]. Prints one JSON object: per-call
 * median / p90 / min [us] of zw_plan_step (2D case II replan), zw_solve_period (case I, all
 * roots, figure 2.8 setting) and the tick evaluations, each timed over batches of calls in a C
 * loop (per-call time = batch time / batch size). Build with -O2 (see the Makefile). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "zw_planner.h"

static double now_us(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static volatile double sink;

static void report(const char *name, double *samples, int n, int batch, double target, int last) {
    qsort(samples, n, sizeof(double), cmp);
    printf("  \"%s\": {\"median_us\": %.6g, \"p90_us\": %.6g, \"min_us\": %.6g, \"calls\": %d, "
           "\"batch\": %d",
           name, samples[n / 2], samples[(int)(0.9 * (n - 1))], samples[0], n * batch, batch);
    if (target > 0.0) printf(", \"target_us\": %.6g", target);
    printf("}%s\n", last ? "" : ",");
}

int main(int argc, char **argv) {
    int n = argc > 1 ? atoi(argv[1]) : 1000, i, k, status;
    double *samples, t, pos[3], vel[3], acc[3], yaw[3];
    const double zmp0[2] = {0.0, 0.1}, swing[3] = {-0.2, -0.1, 0.0};
    double com_pos[2], com_vel[2];
    zw_gait gait;
    zw_step_plan plan;
    zw_case1_problem pr;
    zw_period_solution sol;
    enum { B_REPLAN = 20, B_TICK = 200 };
    if (n < 10) n = 10;
    samples = (double *)malloc(sizeof(double) * (size_t)n); /* the benchmark's own bookkeeping */
    if (samples == NULL) return 1;
    zw_gait_default(&gait);
    printf("{\n");
    for (i = 0; i < n; ++i) {
        t = now_us();
        for (k = 0; k < B_REPLAN; ++k) {
            com_pos[0] = 0.01 * ((i + k) % 5);
            com_pos[1] = 0.02;
            com_vel[0] = 0.15 + 0.001 * ((i + k) % 50);
            com_vel[1] = -0.3 + 0.001 * (k % 7);
            status = zw_plan_step(&gait, com_pos, com_vel, zmp0, ZW_LEFT, swing, NULL, 1.0, &plan);
            sink = plan.step_length[0] + status;
        }
        samples[i] = (now_us() - t) / B_REPLAN;
    }
    report("C: case II 2D replan, zw_plan_step", samples, n, B_REPLAN, 2.0, 0);
    for (i = 0; i < n; ++i) {
        t = now_us();
        for (k = 0; k < B_TICK; ++k) {
            zw_com_at(&plan, 1.0 + 0.0173 * ((i + k) % 200), pos, vel, acc);
            sink = pos[0];
        }
        samples[i] = (now_us() - t) / B_TICK;
    }
    report("C: CoM (pos, vel, acc) at 1 instant, zw_com_at", samples, n, B_TICK, 0.5, 0);
    for (i = 0; i < n; ++i) {
        t = now_us();
        for (k = 0; k < B_TICK; ++k) {
            zw_zmp_at(&plan, 1.0 + 0.0173 * ((i + k) % 200), pos, vel);
            sink = pos[0];
        }
        samples[i] = (now_us() - t) / B_TICK;
    }
    report("C: ZMP at 1 instant, zw_zmp_at", samples, n, B_TICK, 0.0, 0);
    for (i = 0; i < n; ++i) {
        t = now_us();
        for (k = 0; k < B_TICK; ++k) {
            zw_swing_at(&plan, 1.0 + 0.0047 * ((i + k) % 200), pos, vel, acc, yaw);
            sink = pos[0];
        }
        samples[i] = (now_us() - t) / B_TICK;
    }
    report("C: swing foot at 1 instant, zw_swing_at", samples, n, B_TICK, 0.0, 0);
    zw_case1_default(&pr);
    for (i = 0; i < n; ++i) {
        pr.com_vel = 0.9 + 0.2 * (i % 100) / 100.0;
        t = now_us();
        status = zw_solve_period(&pr, &sol);
        samples[i] = now_us() - t;
        sink = sol.period + status;
    }
    report("C: case I all roots, zw_solve_period", samples, n, 1, 50.0, 1);
    printf("}\n");
    free(samples);
    return 0;
}
