/* The fmuResourceLocation URI of fmi2Instantiate as a file system path. */
#ifndef NATIVE_URI_H
#define NATIVE_URI_H

#include <stdlib.h>
#include <string.h>

/* file:///a%20b/resources -> /a b/resources; on Windows file:///C:/x/resources -> C:/x/resources */
static char *resource_path(const char *uri)
{
    const char *path = uri;
    if (strncmp(path, "file://", 7) == 0) {
        path += 7;
        if (strncmp(path, "localhost/", 10) == 0) path += 9;
    } else if (strncmp(path, "file:", 5) == 0) {
        path += 5;
    }
    char *out = malloc(strlen(path) + 1), *o = out;
    if (out == NULL) return NULL;
    for (const char *p = path; *p; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            *o++ = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
#ifdef _WIN32
    if (out[0] == '/' && out[1] && out[2] == ':') memmove(out, out + 1, strlen(out));
#endif
    size_t n = strlen(out);
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    return out;
}

#endif
