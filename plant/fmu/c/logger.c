/* The FMI 2.0 logger callback rigloop hands every FMU instance. FMI's logger is variadic
 * (printf-style), which stable Rust cannot define, so it is this small C function: it formats
 * messages of status fmi2Error (3) or fmi2Fatal (4) into the instance's sink (the
 * componentEnvironment, a struct owned by the Rust side) so that a failed call can be reported
 * with the FMU's own words. Other messages are dropped. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define RIGLOOP_FMI2_MESSAGE 1024

typedef struct {
    char message[RIGLOOP_FMI2_MESSAGE];
} rigloop_fmi2_sink;

void rigloop_fmi2_logger(void *env, const char *instance, int status, const char *category,
                         const char *message, ...) {
    (void)instance;
    (void)category;
    if (env == NULL || message == NULL || status < 3) {
        return;
    }
    rigloop_fmi2_sink *sink = (rigloop_fmi2_sink *)env;
    va_list args;
    va_start(args, message);
    vsnprintf(sink->message, RIGLOOP_FMI2_MESSAGE, message, args);
    va_end(args);
}
