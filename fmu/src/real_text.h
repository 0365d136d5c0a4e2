/* Decimal text of a double that reads back as the same double (messages quote values exactly). */
#ifndef REAL_TEXT_H
#define REAL_TEXT_H

#define REAL_TEXT_SIZE 32

/* Writes the shortest of %.15g, %.16g, %.17g that round-trips; "inf", "-inf", "nan" otherwise. */
const char *real_text(double value, char out[REAL_TEXT_SIZE]);

#endif
