/* zw_planner.c: input checks, the case II replan and tick wrappers around the generated
 * functions, and the case I root finder (see zw_planner.h). Hand-written; no allocation. */
#include "zw_planner.h"

#include <math.h>
#include <stddef.h>

#include "zw_generated.h"

/* Stack work arrays of a generated function F (sizes from zw_generated.h; +1: never empty). */
#define ZW_WORK(F)                                                                            \
    const casadi_real *arg_[F##_SZ_ARG + 1];                                                  \
    casadi_real *res_[F##_SZ_RES + 1];                                                        \
    casadi_int iw_[F##_SZ_IW + 1];                                                            \
    casadi_real w_[F##_SZ_W + 1]

const char *zw_status_string(int status) {
    switch (status) {
    case ZW_OK: return "ok";
    case ZW_NO_ROOT: return "no step period in the search range satisfies the boundedness condition (2.31)";
    case ZW_NO_FEASIBLE_ROOT: return "the boundedness condition (2.31) has roots, none in [period_min, period_max]";
    case ZW_E_PERIOD: return "period must be a finite number in (0, inf) s";
    case ZW_E_DOUBLE_SUPPORT_RATIO: return "double_support_ratio must be a finite number in (0, 1)";
    case ZW_E_SINGLE_SUPPORT_LENGTH: return "single_support_length must be a finite number [m]";
    case ZW_E_LATERAL_SINGLE_SUPPORT_LENGTH: return "lateral_single_support_length must be a finite number [m]";
    case ZW_E_SWING_HEIGHT: return "swing_height must be a finite number in [0, inf) m";
    case ZW_E_COM_HEIGHT: return "com_height must be a finite number in (0, inf) m";
    case ZW_E_GRAVITY: return "gravity must be a finite number in (0, inf) m/s^2";
    case ZW_E_STEP_LENGTH: return "step_length must be a finite number [m]";
    case ZW_E_STEP_WIDTH: return "step_width must be a finite number in [0, inf) m";
    case ZW_E_VELOCITY_POLICY: return "velocity_policy must be ZW_POLICY_MEASURED (0) or ZW_POLICY_THESIS (1)";
    case ZW_E_LANDING_HEIGHT: return "landing_height must be a finite number [m] and use_landing_height 0 or 1";
    case ZW_E_COM_POS: return "com_pos must be 2 finite numbers [m]";
    case ZW_E_COM_VEL: return "com_vel must be 2 finite numbers [m/s]";
    case ZW_E_STANCE_ZMP: return "stance_zmp must be 2 finite numbers [m]";
    case ZW_E_STANCE_SIDE: return "stance_side must be ZW_LEFT (0) or ZW_RIGHT (1)";
    case ZW_E_SWING_START: return "swing_start must be 3 finite numbers [m]";
    case ZW_E_SWING_YAW: return "swing_yaw must be NULL or 2 finite numbers [rad]";
    case ZW_E_T0: return "t0 must be a finite number [s]";
    case ZW_E_T: return "t must be a finite time >= the plan start t0 (1e-9 s tolerance) [s]";
    case ZW_E_V: return "v must be a finite number [m/s]";
    case ZW_E_ZMP0: return "zmp0 must be a finite number [m]";
    case ZW_E_ZMP_VEL0: return "zmp_vel0 must be a finite number [m/s]";
    case ZW_E_SEARCH_RANGE: return "search_lo, search_hi must be finite with 0 < search_lo < search_hi [s]";
    case ZW_E_PERIOD_MIN: return "period_min must be a finite number in [0, inf) s";
    case ZW_E_PERIOD_MAX: return "period_max must be a finite number in (period_min, inf) s";
    case ZW_E_NULL: return "a required pointer argument is NULL";
    default: return "unknown zw_planner status";
    }
}

void zw_gait_default(zw_gait *g) {
    g->period = 1.0;
    g->double_support_ratio = 0.1;
    g->single_support_length = 0.05;
    g->lateral_single_support_length = 0.0;
    g->swing_height = 0.05;
    g->com_height = 0.59;
    g->gravity = 9.81;
    g->step_length = 0.2;
    g->step_width = 0.2;
    g->velocity_policy = ZW_POLICY_MEASURED;
    g->use_landing_height = 0;
    g->landing_height = 0.0;
}

static int finite_n(const double *v, int n) {
    int i;
    if (v == NULL) return 0;
    for (i = 0; i < n; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static int check_gait(const zw_gait *g) {
    if (!(isfinite(g->period) && g->period > 0.0)) return ZW_E_PERIOD;
    if (!(isfinite(g->double_support_ratio) && g->double_support_ratio > 0.0 && g->double_support_ratio < 1.0))
        return ZW_E_DOUBLE_SUPPORT_RATIO;
    if (!isfinite(g->single_support_length)) return ZW_E_SINGLE_SUPPORT_LENGTH;
    if (!isfinite(g->lateral_single_support_length)) return ZW_E_LATERAL_SINGLE_SUPPORT_LENGTH;
    if (!(isfinite(g->swing_height) && g->swing_height >= 0.0)) return ZW_E_SWING_HEIGHT;
    if (!(isfinite(g->com_height) && g->com_height > 0.0)) return ZW_E_COM_HEIGHT;
    if (!(isfinite(g->gravity) && g->gravity > 0.0)) return ZW_E_GRAVITY;
    if (!isfinite(g->step_length)) return ZW_E_STEP_LENGTH;
    if (!(isfinite(g->step_width) && g->step_width >= 0.0)) return ZW_E_STEP_WIDTH;
    if (g->velocity_policy != ZW_POLICY_MEASURED && g->velocity_policy != ZW_POLICY_THESIS)
        return ZW_E_VELOCITY_POLICY;
    if ((g->use_landing_height != 0 && g->use_landing_height != 1) ||
        (g->use_landing_height && !isfinite(g->landing_height)))
        return ZW_E_LANDING_HEIGHT;
    return ZW_OK;
}

int zw_plan_step(const zw_gait *gait, const double com_pos[2], const double com_vel[2],
                 const double stance_zmp[2], int stance_side, const double swing_start[3],
                 const double swing_yaw[2], double t0, zw_step_plan *out) {
    double gv[ZW_GAIT_SIZE], sv[ZW_STATE_SIZE], omega;
    int status, i;
    ZW_WORK(zw_gen_case2_replan);
    if (gait == NULL || out == NULL) return ZW_E_NULL;
    if ((status = check_gait(gait)) != ZW_OK) return status;
    if (!finite_n(com_pos, 2)) return ZW_E_COM_POS;
    if (!finite_n(com_vel, 2)) return ZW_E_COM_VEL;
    if (!finite_n(stance_zmp, 2)) return ZW_E_STANCE_ZMP;
    if (stance_side != ZW_LEFT && stance_side != ZW_RIGHT) return ZW_E_STANCE_SIDE;
    if (!finite_n(swing_start, 3)) return ZW_E_SWING_START;
    if (swing_yaw != NULL && !finite_n(swing_yaw, 2)) return ZW_E_SWING_YAW;
    if (!isfinite(t0)) return ZW_E_T0;
    omega = sqrt(gait->gravity / gait->com_height);
    gv[0] = gait->period;
    gv[1] = gait->double_support_ratio;
    gv[2] = omega;
    gv[3] = gait->single_support_length;
    gv[4] = gait->lateral_single_support_length;
    gv[5] = gait->swing_height;
    gv[6] = gait->step_length;
    gv[7] = gait->step_width;
    gv[8] = (double)gait->velocity_policy;
    sv[0] = stance_side == ZW_LEFT ? -1.0 : 1.0;
    sv[1] = com_pos[0];
    sv[2] = com_pos[1];
    sv[3] = com_vel[0];
    sv[4] = com_vel[1];
    sv[5] = stance_zmp[0];
    sv[6] = stance_zmp[1];
    for (i = 0; i < 3; ++i) sv[7 + i] = swing_start[i];
    sv[10] = gait->use_landing_height ? gait->landing_height : swing_start[2];
    sv[11] = swing_yaw ? swing_yaw[0] : 0.0;
    sv[12] = swing_yaw ? swing_yaw[1] : 0.0;
    sv[13] = t0;
    arg_[0] = gv;
    arg_[1] = sv;
    res_[0] = out->step_length;
    res_[1] = &out->shifts[0][0];
    res_[2] = &out->footholds[0][0];
    res_[3] = out->com_ref_velocity0;
    res_[4] = out->xu_target;
    res_[5] = out->plan;
    res_[6] = out->swing;
    if (zw_gen_case2_replan(arg_, res_, iw_, w_, 0) != 0) return ZW_E_NULL;
    out->t0 = t0;
    out->duration = gait->period;
    out->swing_duration = gait->period * (1.0 - gait->double_support_ratio);
    out->omega = omega;
    out->end = out->plan[1 + ZW_PIECE_SIZE * ZW_N_PIECES];
    out->landing[0] = out->footholds[0][0];
    out->landing[1] = out->footholds[0][1];
    return ZW_OK;
}

static int check_time(double t, double start) {
    return isfinite(t) && t >= start - 1e-9;
}

int zw_com_at(const zw_step_plan *plan, double t, double pos[2], double vel[2], double acc[2]) {
    ZW_WORK(zw_gen_com_at);
    if (plan == NULL || pos == NULL || vel == NULL || acc == NULL) return ZW_E_NULL;
    if (!check_time(t, plan->t0)) return ZW_E_T;
    arg_[0] = plan->plan;
    arg_[1] = &t;
    res_[0] = pos;
    res_[1] = vel;
    res_[2] = acc;
    return zw_gen_com_at(arg_, res_, iw_, w_, 0) == 0 ? ZW_OK : ZW_E_NULL;
}

int zw_zmp_at(const zw_step_plan *plan, double t, double zmp[2], double zmp_vel[2]) {
    ZW_WORK(zw_gen_zmp_at);
    if (plan == NULL || zmp == NULL || zmp_vel == NULL) return ZW_E_NULL;
    if (!check_time(t, plan->t0)) return ZW_E_T;
    arg_[0] = plan->plan;
    arg_[1] = &t;
    res_[0] = zmp;
    res_[1] = zmp_vel;
    return zw_gen_zmp_at(arg_, res_, iw_, w_, 0) == 0 ? ZW_OK : ZW_E_NULL;
}

int zw_swing_at(const zw_step_plan *plan, double t, double pos[3], double vel[3], double acc[3],
                double yaw[3]) {
    ZW_WORK(zw_gen_swing_at);
    if (plan == NULL || pos == NULL || vel == NULL || acc == NULL || yaw == NULL) return ZW_E_NULL;
    if (!check_time(t, plan->swing[0])) return ZW_E_T;
    arg_[0] = plan->swing;
    arg_[1] = &t;
    res_[0] = pos;
    res_[1] = vel;
    res_[2] = acc;
    res_[3] = yaw;
    return zw_gen_swing_at(arg_, res_, iw_, w_, 0) == 0 ? ZW_OK : ZW_E_NULL;
}

/* ---------------------------------------------------------------------------- case I */
void zw_case1_default(zw_case1_problem *p) {
    p->com_height = 0.59;
    p->gravity = 9.81;
    p->v = 0.5;
    p->double_support_ratio = 0.25;
    p->single_support_length = 0.1;
    p->com_pos = 0.0;
    p->com_vel = 1.0;
    p->zmp0 = 0.0;
    p->zmp_vel0 = 0.0;
    p->search_lo = 0.05;
    p->search_hi = 20.0;
    p->period_min = 0.05;
    p->period_max = 2.0;
}

typedef struct {
    double p[ZW_CASE1_N_PARAMS]; /* v, r, d_s, omega, zmp0, zmp_vel0 */
    double target;
} case1_ctx;

/* (x_u*(0, T), d/dT, d2/dT2) through the generated zw_gen_case1_xu. */
static void case1_eval(const case1_ctx *c, double period, double out[3]) {
    ZW_WORK(zw_gen_case1_xu);
    arg_[0] = &period;
    arg_[1] = c->p;
    res_[0] = &out[0];
    res_[1] = &out[1];
    res_[2] = &out[2];
    zw_gen_case1_xu(arg_, res_, iw_, w_, 0);
}

/* deriv 0: (residual, its T derivative); deriv 1: (first, second T derivative of x_u*). */
static void case1_fun(const case1_ctx *c, int deriv, double period, double *f, double *df) {
    double o[3];
    case1_eval(c, period, o);
    if (deriv) {
        *f = o[1];
        *df = o[2];
    } else {
        *f = o[0] - c->target;
        *df = o[1];
    }
}

/* Root in [lo, hi] with f_lo * f_hi <= 0: Newton steps, a bisection when one leaves the bracket
 * (lipm_opt.period._safe_newton). */
static double safe_newton(const case1_ctx *c, int deriv, double lo, double hi, double f_lo,
                          double f_hi, double tol) {
    double x, fx, dfx, step;
    int it;
    if (f_lo == 0.0) return lo;
    if (f_hi == 0.0) return hi;
    x = lo - f_lo * (hi - lo) / (f_hi - f_lo); /* secant start */
    for (it = 0; it < 100; ++it) {
        case1_fun(c, deriv, x, &fx, &dfx);
        if (fabs(fx) <= tol) return x;
        if ((fx < 0.0) == (f_lo < 0.0)) {
            lo = x;
            f_lo = fx;
        } else {
            hi = x;
            f_hi = fx;
        }
        if (hi - lo <= 1e-15 * fmax(1.0, fabs(x))) return x;
        if (dfx != 0.0) {
            step = x - fx / dfx;
            x = (lo < step && step < hi) ? step : 0.5 * (lo + hi);
        } else {
            x = 0.5 * (lo + hi);
        }
    }
    (void)f_hi;
    return x;
}

static void refine_extremum(const case1_ctx *c, const double *grid, const double *xu,
                            const double *dxu, int n, int i, double *t_out, double *v_out) {
    int j;
    double f, df;
    if (0 < i && i < n - 1) {
        j = dxu[i - 1] * dxu[i] <= 0.0 ? i - 1 : i;
        if (dxu[j] * dxu[j + 1] <= 0.0) {
            *t_out = safe_newton(c, 1, grid[j], grid[j + 1], dxu[j], dxu[j + 1], 1e-14);
            case1_fun(c, 0, *t_out, &f, &df);
            *v_out = f + c->target;
            return;
        }
    }
    *t_out = grid[i];
    *v_out = xu[i];
}

int zw_solve_period(const zw_case1_problem *pr, zw_period_solution *out) {
    enum { N = ZW_CASE1_GRID };
    double grid[N], xu[N], dxu[N], res[N], roots[ZW_CASE1_MAX_ROOTS];
    double omega, scale, log_lo, step, df, te, re, tmp;
    int i, j, n_roots = 0, i_max = 0, i_min = 0;
    case1_ctx c;
    ZW_WORK(zw_gen_case1_scan);
    if (pr == NULL || out == NULL) return ZW_E_NULL;
    if (!(isfinite(pr->com_height) && pr->com_height > 0.0)) return ZW_E_COM_HEIGHT;
    if (!(isfinite(pr->gravity) && pr->gravity > 0.0)) return ZW_E_GRAVITY;
    if (!isfinite(pr->v)) return ZW_E_V;
    if (!(isfinite(pr->double_support_ratio) && pr->double_support_ratio > 0.0 &&
          pr->double_support_ratio < 1.0))
        return ZW_E_DOUBLE_SUPPORT_RATIO;
    if (!isfinite(pr->single_support_length)) return ZW_E_SINGLE_SUPPORT_LENGTH;
    if (!isfinite(pr->com_pos)) return ZW_E_COM_POS;
    if (!isfinite(pr->com_vel)) return ZW_E_COM_VEL;
    if (!isfinite(pr->zmp0)) return ZW_E_ZMP0;
    if (!isfinite(pr->zmp_vel0)) return ZW_E_ZMP_VEL0;
    if (!(isfinite(pr->search_lo) && isfinite(pr->search_hi) && pr->search_lo > 0.0 &&
          pr->search_hi > pr->search_lo))
        return ZW_E_SEARCH_RANGE;
    if (!(isfinite(pr->period_min) && pr->period_min >= 0.0)) return ZW_E_PERIOD_MIN;
    if (!(isfinite(pr->period_max) && pr->period_max > pr->period_min)) return ZW_E_PERIOD_MAX;

    omega = sqrt(pr->gravity / pr->com_height);
    c.p[0] = pr->v;
    c.p[1] = pr->double_support_ratio;
    c.p[2] = pr->single_support_length;
    c.p[3] = omega;
    c.p[4] = pr->zmp0;
    c.p[5] = pr->zmp_vel0;
    c.target = pr->com_pos + pr->com_vel / omega;
    scale = 1e-13 * (1.0 + fabs(c.target) + fabs(pr->v) + fabs(pr->single_support_length) +
                     fabs(pr->zmp0));

    /* The scan: a geometric grid (numpy.geomspace) of residuals and slopes. */
    log_lo = log10(pr->search_lo);
    step = (log10(pr->search_hi) - log_lo) / (N - 1);
    arg_[1] = c.p;
    for (i = 0; i < N; ++i) {
        grid[i] = i == 0 ? pr->search_lo : (i == N - 1 ? pr->search_hi : pow(10.0, i * step + log_lo));
        arg_[0] = &grid[i];
        res_[0] = &xu[i];
        res_[1] = &dxu[i];
        zw_gen_case1_scan(arg_, res_, iw_, w_, 0);
        res[i] = xu[i] - c.target;
    }
    for (i = 0; i < N - 1; ++i) {
        if (res[i] * res[i + 1] <= 0.0) {
            if (res[i + 1] == 0.0 && i + 1 < N - 1) continue; /* counted in the next interval */
            roots[n_roots++] = safe_newton(&c, 0, grid[i], grid[i + 1], res[i], res[i + 1], scale);
        } else if (dxu[i] * dxu[i + 1] < 0.0) {
            te = safe_newton(&c, 1, grid[i], grid[i + 1], dxu[i], dxu[i + 1], 1e-14);
            case1_fun(&c, 0, te, &re, &df);
            if (fabs(re) <= 1e3 * scale) {
                roots[n_roots++] = te; /* tangent (double) root */
            } else if (re * res[i] < 0.0) {
                roots[n_roots++] = safe_newton(&c, 0, grid[i], te, res[i], re, scale);
                roots[n_roots++] = safe_newton(&c, 0, te, grid[i + 1], re, res[i + 1], scale);
            }
        }
    }
    for (i = 1; i < n_roots; ++i) /* insertion sort, ascending */
        for (j = i; j > 0 && roots[j - 1] > roots[j]; --j) {
            tmp = roots[j];
            roots[j] = roots[j - 1];
            roots[j - 1] = tmp;
        }
    out->target = c.target;
    out->n_roots = n_roots;
    for (i = 0; i < n_roots; ++i) out->roots[i] = roots[i];
    if (n_roots == 0) {
        for (i = 1; i < N; ++i) {
            if (xu[i] > xu[i_max]) i_max = i;
            if (xu[i] < xu[i_min]) i_min = i;
        }
        refine_extremum(&c, grid, xu, dxu, N, i_max, &out->period_at_xu_max, &out->xu_max);
        refine_extremum(&c, grid, xu, dxu, N, i_min, &out->period_at_xu_min, &out->xu_min);
        return ZW_NO_ROOT;
    }
    for (i = 0; i < n_roots; ++i) {
        if (pr->period_min <= roots[i] && roots[i] <= pr->period_max) {
            out->period = roots[i];
            out->step_length = pr->v * roots[i];
            out->double_support_time = pr->double_support_ratio * roots[i];
            return ZW_OK;
        }
    }
    return ZW_NO_FEASIBLE_ROOT;
}
