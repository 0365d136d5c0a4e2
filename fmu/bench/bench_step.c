/* Raw C cost of the model's communication step (no FMI layer, no importer):
 * usage: bench_step [seconds_per_step=0.1] [h_max=0.02] [steps=200000]
 * prints ns per communication step and per RK4 sub-step. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "model.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    const double h = argc > 1 ? atof(argv[1]) : 0.1;
    const double h_max = argc > 2 ? atof(argv[2]) : 0.02;
    const long steps = argc > 3 ? atol(argv[3]) : 200000;
    ModelData m;
    model_reset(&m);
    m.r[VR_H_MAX] = h_max;
    model_initialize(&m);
    const double t0 = now();
    for (long k = 0; k < steps; k++) {
        /* a slowly varying input keeps the trigonometry honest */
        m.r[VR_V_F] = 1.5;
        m.r[VR_OMEGA1] = (k / 50) % 2 ? 0.1 : -0.1;
        m.r[VR_OMEGA2] = (k / 70) % 2 ? 0.05 : -0.05;
        if (model_do_step(&m, h, NULL) != STEP_DONE) return 1;
    }
    const double elapsed = now() - t0;
    const double substeps = (double)steps * (long)(h / h_max + 0.999999);
    printf("{\"ns_per_step\": %.1f, \"ns_per_substep\": %.2f, \"steps_per_s\": %.0f, "
           "\"x_t\": %.6f}\n",
           1e9 * elapsed / steps, 1e9 * elapsed / substeps, steps / elapsed, m.r[VR_X_T]);
    return 0;
}
