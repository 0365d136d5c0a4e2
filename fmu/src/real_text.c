/* Exact decimal text of doubles for log messages. */
#include "real_text.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

const char *real_text(double value, char out[REAL_TEXT_SIZE]) {
    if (!isfinite(value)) {
        snprintf(out, REAL_TEXT_SIZE, "%s", isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf"));
        return out;
    }
    /* %g with 15 digits is exact for most values people type; 17 always is */
    for (int digits = 15; digits <= 17; digits++) {
        snprintf(out, REAL_TEXT_SIZE, "%.*g", digits, value);
        if (strtod(out, NULL) == value) break;
    }
    return out;
}
