#include "harness.h"

#include <stdarg.h>
#include <string.h>

harness_t H;

static char case_name_buf[200];

void case_begin(const char *fmt, ...)
{
    va_list ap;

    va_start(ap, fmt);
    vsnprintf(case_name_buf, sizeof(case_name_buf), fmt, ap);
    va_end(ap);
    H.case_name = case_name_buf;
    H.case_failed = false;
}

void case_end(void)
{
    if (H.case_failed) {
        H.failed++;
        printf("FAIL %s\n", H.case_name);
    } else {
        H.passed++;
        if (H.verbose) {
            printf("ok   %s\n", H.case_name);
        }
    }
}

void expect_fail(const char *file, int line, const char *fmt, ...)
{
    va_list ap;

    H.case_failed = true;
    printf("  %s:%d: [%s] ", file, line, H.case_name ? H.case_name : "?");
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    printf("\n");
}

int harness_finish(void)
{
    printf("(%u checks)\n", H.checks);
    printf("%u passed, %u failed\n", H.passed, H.failed);
    return H.failed == 0 ? 0 : 1;
}
