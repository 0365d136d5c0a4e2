/* Model-specific configuration: identifiers, variable table and defaults.
 * Value references are indices into ModelData.r; the modelDescription XMLs use the same numbers. */
#ifndef CONFIG_H
#define CONFIG_H

#include <math.h>

#define MODEL_NAME "ArticulatedTractorTrailer"
#define FMI2_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"
#define FMI3_TOKEN "{8c4e810f-3df3-4a00-8276-176fa3c9f003}"

typedef enum {
    VR_TIME = 0,
    /* continuous states (the first six are the authors' order and are outputs) */
    VR_X_T, VR_Y_T, VR_THETA_R, VR_GAMMA, VR_BETA, VR_PHI,
    VR_GAMMA_CMD, VR_PHI_CMD, VR_V_ACT,
    /* their derivatives, same order */
    VR_DER_X_T, VR_DER_Y_T, VR_DER_THETA_R, VR_DER_GAMMA, VR_DER_BETA, VR_DER_PHI,
    VR_DER_GAMMA_CMD, VR_DER_PHI_CMD, VR_DER_V_ACT,
    /* derived outputs */
    VR_THETA_T, VR_X_R, VR_Y_R, VR_X_F, VR_Y_F, VR_THETA_F, VR_X_H, VR_Y_H,
    /* inputs */
    VR_V_F, VR_OMEGA1, VR_OMEGA2,
    /* parameters */
    VR_L_F, VR_L_R, VR_D1, VR_D2, VR_GAMMA_MAX, VR_PHI_MAX,
    VR_X_T0, VR_Y_T0, VR_THETA_R0, VR_GAMMA0, VR_BETA0, VR_PHI0, VR_V_F0,
    VR_TAU_GAMMA, VR_TAU_PHI, VR_TAU_V, VR_H_MAX, VR_BETA_MAX, VR_DRIFT_X, VR_DRIFT_Y,
    N_REALS
} ValueReference;

#define FIRST_STATE VR_X_T
#define FIRST_DERIVATIVE VR_DER_X_T
#define N_STATES 9

typedef enum {
    KIND_INDEPENDENT, /* time: read only */
    KIND_STATE,       /* continuous state: read only (ME: set through SetContinuousStates) */
    KIND_CALCULATED,  /* derivative or derived output: read only */
    KIND_INPUT,       /* settable in every mode except terminated */
    KIND_PARAMETER    /* fixed: settable before initialisation is finished */
} VariableKind;

typedef struct {
    const char *name;
    VariableKind kind;
    double start;    /* default for parameters and inputs */
    double min, max; /* declared in the XML and enforced: inputs when set, parameters at
                        initialisation (and when a saved state is restored) */
} VariableInfo;

#define DEG (3.14159265358979323846 / 180.0)
#define ANY (-INFINITY), INFINITY
#define AT_LEAST(lo) (lo), INFINITY

static const VariableInfo VARIABLES[N_REALS] = {
    [VR_TIME] = {"time", KIND_INDEPENDENT, 0.0, ANY},
    [VR_X_T] = {"x_t", KIND_STATE, 0.0, ANY},
    [VR_Y_T] = {"y_t", KIND_STATE, 0.0, ANY},
    [VR_THETA_R] = {"theta_r", KIND_STATE, 0.0, ANY},
    [VR_GAMMA] = {"gamma", KIND_STATE, 0.0, ANY},
    [VR_BETA] = {"beta", KIND_STATE, 0.0, ANY},
    [VR_PHI] = {"phi", KIND_STATE, 0.0, ANY},
    [VR_GAMMA_CMD] = {"gamma_cmd", KIND_STATE, 0.0, ANY},
    [VR_PHI_CMD] = {"phi_cmd", KIND_STATE, 0.0, ANY},
    [VR_V_ACT] = {"v_act", KIND_STATE, 0.0, ANY},
    [VR_DER_X_T] = {"der(x_t)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_Y_T] = {"der(y_t)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_THETA_R] = {"der(theta_r)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_GAMMA] = {"der(gamma)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_BETA] = {"der(beta)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_PHI] = {"der(phi)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_GAMMA_CMD] = {"der(gamma_cmd)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_PHI_CMD] = {"der(phi_cmd)", KIND_CALCULATED, 0.0, ANY},
    [VR_DER_V_ACT] = {"der(v_act)", KIND_CALCULATED, 0.0, ANY},
    [VR_THETA_T] = {"theta_t", KIND_CALCULATED, 0.0, ANY},
    [VR_X_R] = {"x_r", KIND_CALCULATED, 0.0, ANY},
    [VR_Y_R] = {"y_r", KIND_CALCULATED, 0.0, ANY},
    [VR_X_F] = {"x_f", KIND_CALCULATED, 0.0, ANY},
    [VR_Y_F] = {"y_f", KIND_CALCULATED, 0.0, ANY},
    [VR_THETA_F] = {"theta_f", KIND_CALCULATED, 0.0, ANY},
    [VR_X_H] = {"x_h", KIND_CALCULATED, 0.0, ANY},
    [VR_Y_H] = {"y_h", KIND_CALCULATED, 0.0, ANY},
    [VR_V_F] = {"v_f", KIND_INPUT, 0.0, -30.0, 30.0},
    [VR_OMEGA1] = {"omega1", KIND_INPUT, 0.0, -10.0, 10.0},
    [VR_OMEGA2] = {"omega2", KIND_INPUT, 0.0, -10.0, 10.0},
    [VR_L_F] = {"L_f", KIND_PARAMETER, 0.8, AT_LEAST(0.0)},
    [VR_L_R] = {"L_r", KIND_PARAMETER, 1.3, AT_LEAST(0.0)},
    [VR_D1] = {"d1", KIND_PARAMETER, 0.5, AT_LEAST(0.0)},
    [VR_D2] = {"d2", KIND_PARAMETER, 1.3, AT_LEAST(0.01)},
    [VR_GAMMA_MAX] = {"gamma_max", KIND_PARAMETER, 60.0 * DEG, 0.001, 3.1},
    [VR_PHI_MAX] = {"phi_max", KIND_PARAMETER, 60.0 * DEG, 0.001, 1.5},
    [VR_X_T0] = {"x_t0", KIND_PARAMETER, 0.0, ANY},
    [VR_Y_T0] = {"y_t0", KIND_PARAMETER, 0.0, ANY},
    [VR_THETA_R0] = {"theta_r0", KIND_PARAMETER, 0.0, ANY},
    [VR_GAMMA0] = {"gamma0", KIND_PARAMETER, 0.0, ANY},
    [VR_BETA0] = {"beta0", KIND_PARAMETER, 0.0, ANY},
    [VR_PHI0] = {"phi0", KIND_PARAMETER, 0.0, ANY},
    [VR_V_F0] = {"v_f0", KIND_PARAMETER, 0.0, -30.0, 30.0},
    [VR_TAU_GAMMA] = {"tau_gamma", KIND_PARAMETER, 0.0, AT_LEAST(0.0)},
    [VR_TAU_PHI] = {"tau_phi", KIND_PARAMETER, 0.0, AT_LEAST(0.0)},
    [VR_TAU_V] = {"tau_v", KIND_PARAMETER, 0.0, AT_LEAST(0.0)},
    [VR_H_MAX] = {"h_max", KIND_PARAMETER, 0.02, 1e-6, 0.1},
    [VR_BETA_MAX] = {"beta_max", KIND_PARAMETER, 90.0 * DEG, AT_LEAST(0.001)},
    [VR_DRIFT_X] = {"drift_x", KIND_PARAMETER, 0.0, -1.0, 1.0},
    [VR_DRIFT_Y] = {"drift_y", KIND_PARAMETER, 0.0, -1.0, 1.0},
};

#endif
