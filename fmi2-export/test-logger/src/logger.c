/* The FMI 2.0 logger callback is C-variadic; stable Rust can call such a function but not
 * define one. This shim formats the message and hands it, with the format it was given, to
 * the Rust function at the start of the environment. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void (*fmi2_test_record_fn)(void *env, int status, const char *category, const char *format,
                                    const char *message);
struct fmi2_test_env {
    fmi2_test_record_fn record;
};

void fmi2_test_logger(void *env, const char *instance, int status, const char *category,
                      const char *format, ...) {
    (void)instance;
    if (env == NULL) {
        return;
    }
    fmi2_test_record_fn record = ((struct fmi2_test_env *)env)->record;
    if (format == NULL) {
        record(env, status, category, NULL, "");
        return;
    }
    va_list ap, ap2;
    va_start(ap, format);
    va_copy(ap2, ap);
    int n = vsnprintf(NULL, 0, format, ap);
    va_end(ap);
    char *text = n < 0 ? NULL : malloc((size_t)n + 1);
    if (text == NULL) {
        record(env, status, category, format, format);
    } else {
        vsnprintf(text, (size_t)n + 1, format, ap2);
        record(env, status, category, format, text);
        free(text);
    }
    va_end(ap2);
}
