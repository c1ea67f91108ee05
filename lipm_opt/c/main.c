/* Example: plan one step and the figure 2.8 step period with the generated planner, print them.
 * Build: make (or cmake), run ./zw_example. Every value is printed with 17 significant digits,
 * one "name v1 v2 ..." line each; the zmp-walk tests compare them with the Python planner. */
#include <stdio.h>

#include "zw_planner.h"

static void print_vec(const char *name, const double *v, int n) {
    int i;
    printf("%s", name);
    for (i = 0; i < n; ++i) printf(" %.17g", v[i]);
    printf("\n");
}

int main(void) {
    zw_gait gait;
    zw_step_plan plan;
    zw_case1_problem problem;
    zw_period_solution sol;
    const double com_pos[2] = {0.0, 0.0}, com_vel[2] = {0.07, 0.39};
    const double stance_zmp[2] = {0.0, 0.1}, swing_start[3] = {-0.2, -0.1, 0.0};
    const double t0 = 1.0, times[4] = {1.0, 1.45, 1.95, 4.5};
    double pos[3], vel[3], acc[3], yaw[3], zmp[2], zmp_vel[2];
    int status, k;

    zw_gait_default(&gait); /* T = 1 s, r = 0.1, h_0 = 0.59 m, measured-velocity policy */
    status = zw_plan_step(&gait, com_pos, com_vel, stance_zmp, ZW_LEFT, swing_start, NULL, t0, &plan);
    if (status != ZW_OK) {
        fprintf(stderr, "zw_plan_step: %s\n", zw_status_string(status));
        return 1;
    }
    printf("n_steps %d\n", ZW_N_STEPS);
    print_vec("step_length", plan.step_length, 2);
    print_vec("footholds", &plan.footholds[0][0], 2 * ZW_N_STEPS);
    print_vec("com_ref_velocity0", plan.com_ref_velocity0, 2);
    for (k = 0; k < 4; ++k) {
        zw_com_at(&plan, times[k], pos, vel, acc);
        printf("com %.17g", times[k]);
        print_vec("", pos, 2);
        printf("com_vel %.17g", times[k]);
        print_vec("", vel, 2);
        zw_zmp_at(&plan, times[k], zmp, zmp_vel);
        printf("zmp %.17g", times[k]);
        print_vec("", zmp, 2);
        zw_swing_at(&plan, times[k], pos, vel, acc, yaw);
        printf("swing %.17g", times[k]);
        print_vec("", pos, 3);
    }

    zw_case1_default(&problem); /* figure 2.8 */
    status = zw_solve_period(&problem, &sol);
    if (status != ZW_OK) {
        fprintf(stderr, "zw_solve_period: %s\n", zw_status_string(status));
        return 1;
    }
    print_vec("roots", sol.roots, sol.n_roots);
    print_vec("period", &sol.period, 1);
    return 0;
}
