/* Minimal test harness: cases made of EXPECT checks; the runner prints
 * "N passed, M failed" (cases) and exits non-zero on any failure. */
#ifndef HARNESS_H
#define HARNESS_H

#include <stdbool.h>
#include <stdio.h>

typedef struct {
    unsigned passed;
    unsigned failed;
    unsigned checks;
    bool case_failed;
    const char *case_name;
    bool verbose;
} harness_t;

extern harness_t H;

void case_begin(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void case_end(void);
void expect_fail(const char *file, int line, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
int harness_finish(void);

#define EXPECT(cond, ...)                                  \
    do {                                                   \
        H.checks++;                                        \
        if (!(cond)) {                                     \
            expect_fail(__FILE__, __LINE__, __VA_ARGS__);  \
        }                                                  \
    } while (0)

/* Runs a void(void) function as one case. */
#define RUN(fn)           \
    do {                  \
        case_begin(#fn);  \
        fn();             \
        case_end();       \
    } while (0)

#endif
