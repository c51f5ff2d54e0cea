/* The FMI 2.0 logger callback is C-variadic; stable Rust can call such a function but not
 * define one. This shim formats the message and hands plain strings to Rust. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

/* The environment pointer the master passes to fmi2Instantiate starts with the Rust function
 * that receives the formatted message; no link-time symbol from Rust is needed. */
typedef void (*cosim_forward_fn)(void *env, const char *instance, int status, const char *category,
                                 const char *message);
struct cosim_env {
    cosim_forward_fn forward;
};

static void cosim_log_message(void *env, const char *instance, int status, const char *category,
                              const char *message) {
    if (env == NULL) {
        /* An FMU that loses its environment pointer still gets heard. */
        fprintf(stderr, "[%s] status %d %s: %s\n", instance ? instance : "?", status,
                category ? category : "", message);
        return;
    }
    ((struct cosim_env *)env)->forward(env, instance, status, category, message);
}

void cosim_logger(void *env, const char *instance, int status, const char *category,
                  const char *message, ...) {
    char small[1024];
    va_list ap, ap2;
    if (message == NULL) {
        cosim_log_message(env, instance, status, category, "");
        return;
    }
    va_start(ap, message);
    va_copy(ap2, ap);
    int n = vsnprintf(small, sizeof small, message, ap);
    va_end(ap);
    if (n < 0) {
        cosim_log_message(env, instance, status, category, message);
    } else if ((size_t)n < sizeof small) {
        cosim_log_message(env, instance, status, category, small);
    } else {
        /* Long messages (stack traces from Python FMUs) are kept whole. */
        char *big = malloc((size_t)n + 1);
        if (big != NULL) {
            vsnprintf(big, (size_t)n + 1, message, ap2);
            cosim_log_message(env, instance, status, category, big);
            free(big);
        } else {
            cosim_log_message(env, instance, status, category, small);
        }
    }
    va_end(ap2);
}

/* The memory callbacks, as the FMI 2.0 standard's examples give them. */
void *cosim_calloc(size_t n, size_t size) { return calloc(n, size); }
void cosim_free(void *p) { free(p); }
