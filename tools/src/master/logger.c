/* The master's fmi2CallbackLogger: a C-variadic function (Rust stable cannot define one) that
 * formats the FMU's message with its arguments, printf-style as FMI 2.0 (2.1.5) specifies, and
 * hands the finished string to fmi_master_log (tools/src/master/fmu.rs), which records it. */

/* mingw-w64: the C99 vsnprintf (returns the full length, knows %zu and %lld), not msvcrt's. */
#define __USE_MINGW_ANSI_STDIO 1
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

void fmi_master_log(void *env, const char *instance, int status, const char *category,
                         const char *message);

/* Most messages fit here; a longer one is formatted again into a buffer of its length. */
#define SHORT_MESSAGE 512

void fmi_master_logger(void *env, const char *instance, int status, const char *category,
                            const char *format, ...) {
    char text[SHORT_MESSAGE];
    char *message = text;
    va_list args, again;
    int length;
    if (format == NULL) {
        fmi_master_log(env, instance, status, category, NULL);
        return;
    }
    va_start(args, format);
    va_copy(again, args);
    length = vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (length < 0) {
        /* A format vsnprintf refuses: the format itself says the most. */
        message = (char *)format;
    } else if ((size_t)length >= sizeof text) {
        char *long_text = malloc((size_t)length + 1);
        if (long_text != NULL) {
            vsnprintf(long_text, (size_t)length + 1, format, again);
            message = long_text;
        } /* else: the message cut to the short buffer (vsnprintf ended it with a NUL). */
    }
    va_end(again);
    fmi_master_log(env, instance, status, category, message);
    if (message != text && message != format) {
        free(message);
    }
}
