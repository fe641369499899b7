/* The FMI 2.0 logger is printf-like (variadic), which a ctypes callback cannot receive. This proxy
 * formats the message and hands the finished text to the instance's own (non-variadic) logger.
 * Unlike fmpy's proxy, which keeps one process-wide target, the target travels with each instance
 * as its componentEnvironment (FMI 2.0 passes that pointer back unchanged on every call), so every
 * instance's messages reach its own logger whatever the load order. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*uavcosim_text_logger)(void *env, const char *instance, int status, const char *category,
                                     const char *text);

typedef struct {
    uavcosim_text_logger target;
} uavcosim_log_env;

void uavcosim_log_proxy(void *env, const char *instance, int status, const char *category,
                        const char *format, ...) {
    uavcosim_log_env *e = (uavcosim_log_env *)env;
    if (!e || !e->target) return;
    if (!format) format = "";
    char small[1024];
    va_list ap;
    va_start(ap, format);
    int n = vsnprintf(small, sizeof small, format, ap);
    va_end(ap);
    if (n < 0) {
        e->target(e, instance, status, category, format); /* unformattable: the format text itself */
        return;
    }
    if ((size_t)n < sizeof small) {
        e->target(e, instance, status, category, small);
        return;
    }
    char *big = malloc((size_t)n + 1);
    if (!big) {
        e->target(e, instance, status, category, small); /* truncated rather than lost */
        return;
    }
    va_start(ap, format);
    vsnprintf(big, (size_t)n + 1, format, ap);
    va_end(ap);
    e->target(e, instance, status, category, big);
    free(big);
}
