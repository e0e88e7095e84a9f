/*
 * RoadProfile: a dual-track road profile played back at the front axle of a vehicle moving at
 * `speed`, as an FMI 2.0 co-simulation FMU without Python (and FMI 3.0 with FMU_FMI3: the
 * version-neutral road_* functions under two thin faces, at the end of this file). Outputs road_left and road_right
 * [m] (heights in the crossfall plane, as every vehicle FMU of the project takes them) and
 * x_front [m], the station of the front axle: x_front = first station + speed * t, and the
 * road's geometry there: road_crossfall [1] (+ = left side lower) and road_curvature [1/m]
 * (+ = curving left), 0 and 0 on a road without geometry. Between stations every output is
 * interpolated linearly; at a master step of spacing / speed they are the samples themselves,
 * as `harness drive` feeds them.
 *
 * The profile is the one in the FMU's resources (resources/profile.csv, written by
 * `python -m harness road-fmu`, generated or converted with the harness's own code), or the
 * CSV (x,left,right in m, as `harness profile` writes) or ERD file named by the String
 * parameter `profile`. A CSV may carry the geometry in two more columns, crossfall and
 * curvature (both or neither; harness/toolchain/road_fmu.py writes them from --geometry), checked
 * against the limits of harness/road/geometry.py. The file is read with the rules of
 * harness/road/profile_io.py
 * (tests/test_road_fmu.py holds the two readers to the same values and words): refused from its
 * file system entry when it is no regular file or too big, then read a line at a time and refused
 * at a NUL byte or a line too long for a text profile. Past the profile's end the step returns
 * fmi2Error, never silent zeros; an experiment whose stop time lies past it is warned of when
 * initialisation ends (fmi2Warning), when the speed is known.
 */

#define FMU_HAS_STRINGS
#define _POSIX_C_SOURCE 200809L /* strdup, strtok_r: the sources build as strict C11 too */
#include <ctype.h>
#include <strings.h>
#include <sys/stat.h>

#include "fmi2_common.h"
#include "road_variables.h"
#ifndef FMU_FMI3
#include "uri.h" /* FMI 2.0 passes the resources as a URI, FMI 3.0 as a path */
#endif

typedef struct {
    FmuBase base;
    double speed, crossfall;
    char *profile;     /* path parameter; "" = the one in the resources */
    char *resources;   /* the FMU's resources folder */
    char *description; /* resources/road.txt: what the shipped road is */
    double *x, *left, *right;
    double *crossfall_track, *curvature; /* per sample; NULL: a road without geometry */
    size_t *line; /* CSV: the file line of each sample, for messages; 0 for ERD */
    size_t n;
    int loaded;
    double outputs[5]; /* road_left, road_right, x_front, road_crossfall, road_curvature */
} Road;

#define MAX_ROAD_HEIGHT 1.0e4
/* harness/road/geometry.py: the models' small-angle crossfall (15 %) and the sharpest path they
 * are meant for (a 10 m radius). */
#define MAX_ABS_CROSSFALL 0.15
#define MAX_ABS_CURVATURE 0.1

/* ----- reading a profile (harness/road/profile_io.py) ---------------------------------------- */

/* The largest profile file read [bytes], profile_io.MAX_PROFILE_BYTES: the harness's longest
 * road, 10 million samples (harness/road/generator.py), of at most 64 bytes a line. */
#define MAX_PROFILE_BYTES 640000000LL

#ifdef _WIN32
typedef struct _stati64 FileInfo;
#define file_info _stati64
#else
typedef struct stat FileInfo;
#define file_info stat
#endif

/* Why path cannot be a profile, judged from its file system entry alone, before it is opened
 * (a FIFO would block the open, a device or a huge file would be read without end); 0 if it
 * can. profile_io._file_problem, word for word. */
static int file_problem(const char *path, char *error, size_t size)
{
    FileInfo info;
    if (file_info(path, &info) != 0) {
        snprintf(error, size, "%s: no such file", path);
        return -1;
    }
    const char *kind = NULL;
    if (S_ISDIR(info.st_mode)) {
        snprintf(error, size, "%s: is a folder, not a profile file", path);
        return -1;
    }
    if (S_ISFIFO(info.st_mode)) kind = "FIFO";
    else if (S_ISCHR(info.st_mode)) kind = "character device";
#ifdef S_ISBLK
    else if (S_ISBLK(info.st_mode)) kind = "block device";
#endif
#ifdef S_ISSOCK
    else if (S_ISSOCK(info.st_mode)) kind = "socket";
#endif
    else if (!S_ISREG(info.st_mode)) kind = "special file";
    if (kind != NULL) {
        snprintf(error, size, "%s: is a %s, not a regular file; a profile is a CSV or ERD file", path, kind);
        return -1;
    }
    if ((long long)info.st_size > MAX_PROFILE_BYTES) {
        snprintf(error, size,
            "%s: %lld bytes is more than a profile file may have, %lld bytes (10 million samples,"
            " the longest road the harness makes, at up to 64 bytes a line); split the road",
            path, (long long)info.st_size, MAX_PROFILE_BYTES);
        return -1;
    }
    return 0;
}

/* A whole small file (the shipped road's description), or NULL. */
static char *read_file(const char *path)
{
    FILE *file = fopen(path, "rb");
    if (file == NULL) return NULL;
    fseek(file, 0, SEEK_END);
    long length = ftell(file);
    fseek(file, 0, SEEK_SET);
    char *text = length >= 0 ? malloc((size_t)length + 1) : NULL;
    if (text != NULL) text[fread(text, 1, (size_t)length, file)] = '\0';
    fclose(file);
    return text;
}

/* The longest line a profile may have [bytes], its '\n' not counted, profile_io.MAX_LINE_BYTES:
 * room for any header or metadata line (the harness's longest is a few hundred bytes). */
#define MAX_LINE_BYTES 1048576
/* The file is read in blocks of profile_io.FIRST_BLOCK_BYTES, each checked before a line of it
 * is parsed. */
#define BLOCK_BYTES 65536

/* The file is read a block at a time and handed out a line at a time, so that reading costs the
 * samples' memory, not the file's. A NUL byte or a line longer than MAX_LINE_BYTES is no text
 * profile: refused in the block it is met in, in profile_io._TextFile's words. */
typedef struct {
    FILE *file;
    const char *path;
    char *error;
    size_t size;
    char *block;
    size_t next, filled;  /* block[next, filled) is still to be handed out */
    long long offset;     /* the file offset of the next block */
    long long line;       /* the line (from 1) the next block begins in */
    long long line_start; /* the offset of that line's first byte */
    char *text;           /* the current line, without its '\n' */
    size_t capacity;
} Lines;

static int out_of_memory(const char *path, char *error, size_t size)
{
    snprintf(error, size, "%s: out of memory", path);
    return -1;
}

/* Reads and checks the next block: 1, 0 at the end of the file, -1 refused. Only the line that
 * began before the block can exceed the limit in it (a block is shorter than the limit). */
static int read_block(Lines *lines)
{
    char *block = lines->block;
    size_t size = lines->filled = fread(block, 1, BLOCK_BYTES, lines->file);
    lines->next = 0;
    if (size == 0) return 0;
    const char *nul = memchr(block, '\0', size), *newline = memchr(block, '\n', size);
    long long too_long = lines->line_start + MAX_LINE_BYTES - lines->offset; /* the byte too many */
    if (too_long >= (long long)size || (newline != NULL && newline - block <= too_long)) too_long = -1;
    if (nul != NULL && (too_long < 0 || nul - block <= too_long)) {
        snprintf(lines->error, lines->size,
            "%s: byte %lld is a NUL byte: a binary file, not a CSV or ERD text profile",
            lines->path, lines->offset + (long long)(nul - block));
        return -1;
    }
    if (too_long >= 0) {
        snprintf(lines->error, lines->size,
            "%s: line %lld is longer than %d bytes, the longest line a profile may have;"
            " not a CSV or ERD text profile",
            lines->path, lines->line, MAX_LINE_BYTES);
        return -1;
    }
    for (; newline != NULL; newline = memchr(newline + 1, '\n', size - (size_t)(newline + 1 - block))) {
        lines->line++;
        lines->line_start = lines->offset + (newline + 1 - block);
    }
    lines->offset += (long long)size;
    return 1;
}

/* The next line without its '\n': 1, or 0 at the end of the file, -1 refused or out of memory
 * (the error written). */
static int next_line(Lines *lines)
{
    size_t used = 0;
    for (;;) {
        if (lines->next == lines->filled) {
            int status = read_block(lines);
            if (status <= 0) {
                if (status == 0 && lines->text != NULL) lines->text[used] = '\0';
                return status < 0 ? -1 : used > 0;
            }
        }
        const char *start = lines->block + lines->next;
        const char *newline = memchr(start, '\n', lines->filled - lines->next);
        size_t length = newline != NULL ? (size_t)(newline - start) : lines->filled - lines->next;
        if (used + length + 1 > lines->capacity) { /* at most MAX_LINE_BYTES + 1: read_block */
            size_t grown = lines->capacity ? lines->capacity : 4096;
            while (grown < used + length + 1) grown *= 2;
            char *more = realloc(lines->text, grown);
            if (more == NULL) return out_of_memory(lines->path, lines->error, lines->size);
            lines->text = more;
            lines->capacity = grown;
        }
        memcpy(lines->text + used, start, length);
        used += length;
        lines->next += length + (newline != NULL);
        if (newline != NULL) {
            lines->text[used] = '\0';
            return 1;
        }
    }
}

/* The next line that is not empty (ERD, as strtok on '\n' reads it), as next_line. */
static int next_filled_line(Lines *lines)
{
    int status;
    while ((status = next_line(lines)) == 1 && !lines->text[0]) continue;
    return status;
}

/* Grows *track to hold `grown` samples: 0, or -1 out of memory (the old block kept). */
static int grow(double **track, size_t grown)
{
    double *more = realloc(*track, grown * sizeof(double));
    if (more == NULL) return -1;
    *track = more;
    return 0;
}

/* Appends a sample: value = {x, left, right[, crossfall, curvature]}, the geometry only when the
 * road has it (geometry != 0); the geometry tracks cost memory only then. */
static int append(Road *r, size_t *capacity, const double *value, int geometry, size_t line)
{
    if (r->n == *capacity) {
        size_t grown = *capacity ? 2 * *capacity : 4096;
        int failed = grow(&r->x, grown) | grow(&r->left, grown) | grow(&r->right, grown);
        if (geometry) failed |= grow(&r->crossfall_track, grown) | grow(&r->curvature, grown);
        size_t *nline = realloc(r->line, grown * sizeof(size_t));
        if (nline) r->line = nline;
        if (failed || !nline) return -1;
        *capacity = grown;
    }
    r->x[r->n] = value[0];
    r->left[r->n] = value[1];
    r->right[r->n] = value[2];
    if (geometry) {
        r->crossfall_track[r->n] = value[3];
        r->curvature[r->n] = value[4];
    }
    r->line[r->n] = line;
    r->n++;
    return 0;
}

static char *trim(char *s)
{
    while (isspace((unsigned char)*s)) s++;
    char *end = s + strlen(s);
    while (end > s && isspace((unsigned char)end[-1])) *--end = '\0';
    return s;
}

/* A CSV field without its surrounding blanks and double quotes, as pandas reads "1.5". */
static char *unquote(char *field)
{
    char *s = trim(field);
    size_t n = strlen(s);
    if (n >= 2 && s[0] == '"' && s[n - 1] == '"') {
        s[n - 1] = '\0';
        s = trim(s + 1);
    }
    return s;
}

/* The CSV columns read: the profile's, then the optional geometry (both or neither). */
#define CSV_COLUMNS 5
static const char *const CSV_NAMES[CSV_COLUMNS] = {"x", "left", "right", "crossfall", "curvature"};

/* Finds the columns in the header line: the number of columns to read (3, or 5 with geometry),
 * or -1 with the error written. */
static int csv_header(char **fields, int n, int *column, const char *path, char *error, size_t size)
{
    for (int i = 0; i < n; i++) {
        char *name = unquote(fields[i]);
        for (char *c = name; *c; c++) *c = (char)tolower((unsigned char)*c);
        for (int k = 0; k < CSV_COLUMNS; k++)
            if (!strcmp(name, CSV_NAMES[k])) column[k] = i;
    }
    char missing[64] = "";
    for (int k = 0; k < 3; k++)
        if (column[k] < 0) {
            if (*missing) strcat(missing, ", ");
            strcat(missing, CSV_NAMES[k]);
        }
    if (*missing) {
        snprintf(error, size, "%s: needs columns x,left,right; missing %s", path, missing);
        return -1;
    }
    if ((column[3] < 0) != (column[4] < 0)) {
        snprintf(error, size, "%s: a road's geometry needs both columns crossfall and curvature; missing %s",
            path, CSV_NAMES[column[3] < 0 ? 3 : 4]);
        return -1;
    }
    return column[3] < 0 ? 3 : CSV_COLUMNS;
}

/* Plain CSV with a header naming x, left and right (any order), and optionally crossfall and
 * curvature, or the older form whose first line is "# {json}". As pandas reads it: a UTF-8
 * byte-order mark, blank lines and quotes around fields are skipped, and line numbers count every
 * line of the file. */
static int read_csv(Road *r, const char *path, Lines *lines, char *error, size_t size)
{
    size_t capacity = 0, line_number = 0;
    int column[CSV_COLUMNS] = {-1, -1, -1, -1, -1}, wanted = 0, status;
    while ((status = next_line(lines)) == 1) {
        char *line = lines->text;
        line_number++;
        if (line_number == 1 && !strncmp(line, "\xEF\xBB\xBF", 3)) line += 3;
        char *content = trim(line);
        if (!*content) continue;
        if (line_number == 1 && content[0] == '#') continue;
        char *fields[64];
        int n = 0;
        for (char *p = content; n < 64;) {
            fields[n++] = p;
            char *comma = strchr(p, ',');
            if (comma == NULL) break;
            *comma = '\0';
            p = comma + 1;
        }
        if (!wanted) {
            if ((wanted = csv_header(fields, n, column, path, error, size)) < 0) return -1;
            continue;
        }
        double value[CSV_COLUMNS];
        for (int k = 0; k < wanted; k++) {
            char *field = column[k] < n ? unquote(fields[column[k]]) : (char *)"";
            char *end;
            if (!*field) {
                snprintf(error, size, "%s: missing value in column '%s' at data row %zu (line %zu)",
                    path, CSV_NAMES[k], r->n + 1, line_number);
                return -1;
            }
            value[k] = strtod(field, &end);
            if (*trim(end)) {
                snprintf(error, size, "%s: non-numeric value '%s' in column '%s' at data row %zu (line %zu)",
                    path, field, CSV_NAMES[k], r->n + 1, line_number);
                return -1;
            }
        }
        if (append(r, &capacity, value, wanted == CSV_COLUMNS, line_number) != 0)
            return out_of_memory(path, error, size);
    }
    return status < 0 ? -1 : 0;
}

static double unit_scale(const char *unit)
{
    static const struct { const char *name; double scale; } UNITS[] = {
        {"m", 1.0}, {"mm", 1e-3}, {"cm", 1e-2}, {"in", 0.0254}, {"ft", 0.3048}, {"mils", 2.54e-5}};
    char lower[16] = "";
    for (size_t i = 0; unit[i] && i < sizeof lower - 1; i++) lower[i] = (char)tolower((unsigned char)unit[i]);
    for (size_t i = 0; i < sizeof UNITS / sizeof UNITS[0]; i++)
        if (!strcmp(lower, UNITS[i].name)) return UNITS[i].scale;
    return NAN;
}

/* The text form of ERD: ERDFILEV2.00, "NCHAN, NSCAN, NSKIP, TYPE, NKEY, DX, X0", keyword lines
 * (SHORTNAM picks the tracks, UNITSNAM and XUNITS the units), END, the data. */
static int read_erd(Road *r, const char *path, Lines *lines, char *error, size_t size)
{
    int status = next_filled_line(lines);
    if (status < 0) return -1;
    if (status == 0 || strncmp(trim(lines->text), "ERDFILEV", 8) != 0) {
        snprintf(error, size, "%s: first line must be 'ERDFILEV2.00'", path);
        return -1;
    }
    double storage[7] = {0};
    int count = 0;
    status = next_filled_line(lines);
    if (status < 0) return -1;
    for (char *p = status ? lines->text : NULL; p != NULL && count < 7;) {
        while (*p == ',' || isspace((unsigned char)*p)) p++;
        if (!*p) break;
        char *end;
        storage[count] = strtod(p, &end);
        if (end == p) break;
        count++;
        p = end;
    }
    if (count < 6) {
        snprintf(error, size, "%s: line 2 must be 'NCHAN, NSCAN, NSKIP, TYPE, NKEY, DX, X0'", path);
        return -1;
    }
    int channels = (int)storage[0];
    long scans = (long)storage[1];
    double dx = storage[5], x0 = count > 6 ? storage[6] : 0.0;
    char names[512] = "", units[512] = "", x_units[64] = "m";
    int ended = 0;
    while ((status = next_filled_line(lines)) == 1) {
        char *line = lines->text, *content = trim(line);
        if (!strcasecmp(content, "END")) {
            ended = 1;
            break;
        }
        if (!strncasecmp(line, "SHORTNAM", 8)) snprintf(names, sizeof names, "%s", line + 8);
        if (!strncasecmp(line, "UNITSNAM", 8)) snprintf(units, sizeof units, "%s", line + 8);
        if (!strncasecmp(line, "XUNITS", 6) && strlen(line) > 8) sscanf(line + 8, "%63s", x_units);
    }
    if (status < 0) return -1;
    if (!ended) {
        snprintf(error, size, "%s: no END line closes the header", path);
        return -1;
    }
    if (channels < 2) {
        snprintf(error, size, "%s: %d channel(s); a dual-track profile needs 2", path, channels);
        return -1;
    }
    if (!(isfinite(dx) && dx > 0)) {
        char value[64];
        snprintf(error, size, "%s: sample interval DX must be > 0, got %s", path, repr(value, sizeof value, dx));
        return -1;
    }
    int left = -1, right = -1, index = 0;
    double scale[64];
    char *saveptr = NULL;
    for (char *name = strtok_r(names, " \t", &saveptr); name; name = strtok_r(NULL, " \t", &saveptr), index++) {
        if (left < 0 && tolower((unsigned char)name[0]) == 'l') left = index;
        if (right < 0 && tolower((unsigned char)name[0]) == 'r') right = index;
    }
    if (left < 0) left = 0;
    if (right < 0) right = 1;
    if (left >= channels || right >= channels || channels > 64) {
        snprintf(error, size, "%s: %d channels: this reader takes up to 64, the tracks among them", path, channels);
        return -1;
    }
    index = 0;
    for (int i = 0; i < 64; i++) scale[i] = 1.0;
    for (char *unit = strtok_r(units, " \t", &saveptr); unit && index < 64; unit = strtok_r(NULL, " \t", &saveptr)) {
        scale[index] = unit_scale(unit);
        if (index < channels && isnan(scale[index])) {
            snprintf(error, size, "%s: unknown unit '%s'; known: m, mm, cm, in, ft, mils", path, unit);
            return -1;
        }
        index++;
    }
    if (isnan(unit_scale(x_units))) {
        snprintf(error, size, "%s: unknown unit '%s'; known: m, mm, cm, in, ft, mils", path, x_units);
        return -1;
    }
    double x_scale = unit_scale(x_units);
    size_t capacity = 0;
    long taken = 0;
    double row[64];
    int in_row = 0;
    while ((status = next_filled_line(lines)) == 1) {
        for (char *p = lines->text;;) {
            while (*p == ',' || isspace((unsigned char)*p)) p++;
            if (!*p) break;
            char *end;
            double value = strtod(p, &end);
            if (end == p) {
                int length = 0;
                while (p[length] && p[length] != ',' && !isspace((unsigned char)p[length])) length++;
                snprintf(error, size, "%s: non-numeric value '%.*s' in the data", path, length, p);
                return -1;
            }
            p = end;
            if (in_row < 64) row[in_row] = value;
            if (++in_row == channels) {
                double sample[3] = {(x0 + dx * (double)taken) * x_scale, row[left] * scale[left],
                    row[right] * scale[right]};
                if (append(r, &capacity, sample, 0, 0) != 0)
                    return out_of_memory(path, error, size);
                in_row = 0;
                taken++;
            }
        }
    }
    if (status < 0) return -1;
    if (taken != scans || in_row != 0) {
        snprintf(error, size,
            "%s: unequal or truncated tracks: %ld numbers where the header promises %ld samples x %d channels",
            path, taken * channels + in_row, scans, channels);
        return -1;
    }
    return 0;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* "at data row N (line M)" for CSV, "at sample N" for ERD. */
static const char *where(char *buffer, size_t size, const Road *r, size_t index, int csv)
{
    if (csv) snprintf(buffer, size, "at data row %zu (line %zu)", index + 1, r->line[index]);
    else snprintf(buffer, size, "at sample %zu", index + 1);
    return buffer;
}

/* The checks every profile passes, in profile_io._checked's order and words: enough samples,
 * finite values, road heights, uniform increasing stations (judged against the median step). */
static int check_profile(const Road *r, const char *path, int csv, char *error, size_t size)
{
    char a[64], at[96];
    if (r->n < 2) {
        snprintf(error, size, "%s: a profile needs at least 2 samples, got %zu", path, r->n);
        return -1;
    }
    const double *const tracks[3] = {r->x, r->left, r->right};
    static const char *const NAMES[3] = {"x", "left", "right"};
    for (int k = 0; k < 3; k++)
        for (size_t i = 0; i < r->n; i++)
            if (!isfinite(tracks[k][i])) {
                snprintf(error, size, "%s: non-finite %s %s %s", path, NAMES[k],
                    repr(a, sizeof a, tracks[k][i]), where(at, sizeof at, r, i, csv));
                return -1;
            }
    for (int k = 1; k < 3; k++)
        for (size_t i = 0; i < r->n; i++)
            if (fabs(tracks[k][i]) > MAX_ROAD_HEIGHT) {
                snprintf(error, size,
                    "%s: %s height %.6g m %s is beyond +-10000 m: not a road height in metres"
                    " (check the units)",
                    path, NAMES[k], tracks[k][i], where(at, sizeof at, r, i, csv));
                return -1;
            }
    double *steps = malloc((r->n - 1) * sizeof(double));
    if (steps == NULL) {
        snprintf(error, size, "%s: out of memory", path);
        return -1;
    }
    for (size_t i = 1; i < r->n; i++) steps[i - 1] = r->x[i] - r->x[i - 1];
    qsort(steps, r->n - 1, sizeof(double), compare_doubles);
    size_t m = r->n - 1;
    double median = m % 2 ? steps[m / 2] : 0.5 * (steps[m / 2 - 1] + steps[m / 2]);
    free(steps);
    if (!(median > 0)) {
        snprintf(error, size, "%s: stations must increase", path);
        return -1;
    }
    size_t worst = 0;
    for (size_t i = 1; i < m; i++)
        if (fabs(r->x[i + 1] - r->x[i] - median) > fabs(r->x[worst + 1] - r->x[worst] - median)) worst = i;
    double step = r->x[worst + 1] - r->x[worst];
    if (fabs(step - median) > 1e-3 * median) {
        snprintf(error, size, "%s: non-uniform spacing: step %.6g m at x = %.6g m where the rest are %.6g m",
            path, step, r->x[worst], median);
        return -1;
    }
    return 0;
}

/* The geometry's checks, in the words of harness/road/geometry.py (check_geometry): finite, and
 * within the models' crossfall and curvature. */
static int check_geometry(const Road *r, const char *path, char *error, size_t size)
{
    if (r->crossfall_track == NULL) return 0;
    char a[64], at[96];
    const double *const tracks[2] = {r->crossfall_track, r->curvature};
    static const char *const NAMES[2] = {"crossfall", "curvature"};
    static const double LIMITS[2] = {MAX_ABS_CROSSFALL, MAX_ABS_CURVATURE};
    static const char *const MEANINGS[2] = {"15 %, the models' small-angle range", "1/10 m, a 10 m radius"};
    for (int k = 0; k < 2; k++)
        for (size_t i = 0; i < r->n; i++) {
            if (!isfinite(tracks[k][i])) {
                snprintf(error, size, "%s: non-finite %s %s %s", path, NAMES[k],
                    repr(a, sizeof a, tracks[k][i]), where(at, sizeof at, r, i, 1));
                return -1;
            }
            if (fabs(tracks[k][i]) > LIMITS[k]) {
                snprintf(error, size, "%s: %s %g at x = %g m is beyond +-%g (%s)", path, NAMES[k],
                    tracks[k][i], r->x[i], LIMITS[k], MEANINGS[k]);
                return -1;
            }
        }
    return 0;
}

/* The file the profile is read from: the parameter's, or the one in the resources. */
static void profile_path(const Road *r, char *path, size_t size)
{
    if (r->profile && r->profile[0]) snprintf(path, size, "%s", r->profile);
    else snprintf(path, size, "%s/profile.csv", r->resources ? r->resources : ".");
}

static int load(Road *r, char *error, size_t size)
{
    char path[4096];
    profile_path(r, path, sizeof path);
    if (file_problem(path, error, size) != 0) return -1;
    Lines lines = {.file = fopen(path, "rb"), .path = path, .error = error, .size = size, .line = 1};
    if (lines.file == NULL) {
        snprintf(error, size, "%s: no such file", path);
        return -1;
    }
    if ((lines.block = malloc(BLOCK_BYTES)) == NULL) {
        fclose(lines.file);
        return out_of_memory(path, error, size);
    }
    r->n = 0;
    free(r->crossfall_track);
    free(r->curvature);
    r->crossfall_track = r->curvature = NULL;
    size_t n = strlen(path);
    int erd = n > 4 && !strcasecmp(path + n - 4, ".erd");
    int status = erd ? read_erd(r, path, &lines, error, size) : read_csv(r, path, &lines, error, size);
    fclose(lines.file);
    free(lines.block);
    free(lines.text);
    if (status == 0) status = check_profile(r, path, !erd, error, size);
    if (status == 0) status = check_geometry(r, path, error, size);
    return status;
}

/* The station of the front axle at time_s. */
static double front_station(const Road *r, double time_s)
{
    return r->x[0] + r->speed * (time_s - r->base.start_time);
}

/* 1 when the front axle at station x is past the end of the profile (beyond its last station by
 * more than a millionth of a sample's spacing, so that a time rounded to the last station is not). */
static int past_the_end(const Road *r, double x)
{
    double spacing = (r->x[r->n - 1] - r->x[0]) / (double)(r->n - 1);
    return x > r->x[r->n - 1] + 1e-6 * spacing;
}

/* The time the front axle reaches the end of the profile [s]. */
static double end_time(const Road *r)
{
    return r->base.start_time + (r->x[r->n - 1] - r->x[0]) / r->speed;
}

/* "past the end of the road, which the front axle reaches at t = T s at speed = V m/s": the words
 * of the warning of a stop time beyond it and of the refused step. */
static void past_the_end_words(const Road *r, char *out, size_t size)
{
    char t[64], v[64];
    snprintf(out, size, "past the end of the road, which the front axle reaches at t = %s s at speed = %s m/s",
        repr(t, sizeof t, end_time(r)), repr(v, sizeof v, r->speed));
}

/* The heights and the geometry at time_s; -1 when the front axle is past the end of the
 * profile. */
static int heights_at(Road *r, double time_s)
{
    double x = front_station(r, time_s);
    double spacing = (r->x[r->n - 1] - r->x[0]) / (double)(r->n - 1);
    if (past_the_end(r, x)) return -1;
    double position = (x - r->x[0]) / spacing;
    size_t i = position <= 0 ? 0 : (size_t)position;
    if (i >= r->n - 1) i = r->n - 2;
    double w = position - (double)i;
    if (w < 0) w = 0;
    if (w > 1) w = 1;
    r->outputs[0] = (1 - w) * r->left[i] + w * r->left[i + 1];
    r->outputs[1] = (1 - w) * r->right[i] + w * r->right[i + 1];
    r->outputs[2] = x;
    r->outputs[3] = r->outputs[4] = 0.0; /* a road without geometry: 0 and 0, exactly */
    if (r->crossfall_track != NULL) {
        r->outputs[3] = (1 - w) * r->crossfall_track[i] + w * r->crossfall_track[i + 1];
        r->outputs[4] = (1 - w) * r->curvature[i] + w * r->curvature[i + 1];
    }
    return 0;
}

static int model_prepare(fmi2Component c, char *error, size_t size)
{
    Road *r = c;
    if (r->loaded) return 0;
    char value[64];
    /* the vehicles' checks and words (vehicle_face.h, range_problems), the range of
     * road_variables.h (harness/toolchain/road_fmu.py: the vehicles' speeds) */
    if (!isfinite(r->speed)) {
        snprintf(error, size, "ParameterError: parameter 'speed' must be finite, got %s",
            repr(value, sizeof value, r->speed));
        return -1;
    }
    if (r->speed <= 0.0) {
        snprintf(error, size, "ParameterError: parameter 'speed' must be > 0 m/s, got %s",
            repr(value, sizeof value, r->speed));
        return -1;
    }
    if (!(MIN_SPEED <= r->speed && r->speed <= MAX_SPEED)) {
        snprintf(error, size,
            "ParameterError: parameter 'speed' = %s m/s is outside %g to %g m/s, the range the model admits for %s",
            repr(value, sizeof value, r->speed), MIN_SPEED, MAX_SPEED, SPEED_KIND);
        return -1;
    }
    strcpy(error, "ProfileFileError: ");
    size_t used = strlen(error);
    if (load(r, error + used, size - used) != 0) return -1;
    heights_at(r, r->base.start_time);
    r->loaded = 1;
    return 0;
}

/* ----- the FMI face, for both standards ---------------------------------------------------- */

#ifdef FMU_FMI3
#define REAL "Float64" /* the type of the Real variables, in the face's words */
#else
#define REAL "Real"
#endif

static void model_defaults(fmi2Component c)
{
    Road *r = c;
    r->speed = DEFAULT_SPEED;
    r->crossfall = 0.0;
    free(r->profile);
    r->profile = strdup("");
    r->base.phase = INSTANTIATED;
    r->loaded = 0;
    memset(r->outputs, 0, sizeof r->outputs);
}

/* Once initialisation has ended (with logEvents on): the road played, and when the front axle
 * reaches its end (a master's stop time). */
static void model_initialised(fmi2Component c)
{
    Road *r = c;
    char path[4096], x0[64], x1[64], speed[64], end[64];
    profile_path(r, path, sizeof path);
    fmu_log(&r->base, FMU_OK,
        "road: %s%s, %zu samples from x = %s m to %s m; at speed = %s m/s the front axle reaches its end at t = %s s",
        r->profile && r->profile[0] ? "profile " : "the shipped profile resources/profile.csv",
        r->profile && r->profile[0] ? path : "", r->n, repr(x0, sizeof x0, r->x[0]),
        repr(x1, sizeof x1, r->x[r->n - 1]), repr(speed, sizeof speed, r->speed),
        repr(end, sizeof end, end_time(r)));
}

/* Once initialisation has ended: an experiment whose stop time is past the end of the road,
 * where every step would be refused (road_do_step), is warned of, now that the speed is known. */
static int model_warning(fmi2Component c, char *message, size_t size)
{
    Road *r = c;
    if (!r->base.stop_time_defined || !past_the_end(r, front_station(r, r->base.stop_time))) return 0;
    char stop[64], words[256];
    past_the_end_words(r, words, sizeof words);
    snprintf(message, size, "the experiment's stop time %s s is %s; steps beyond it are refused",
        repr(stop, sizeof stop, r->base.stop_time), words);
    return 1;
}

/* resources: the FMU's resources folder as a path (NULL: none; "." is looked in). */
static Road *road_instantiate(const FmuSetup *s)
{
    Road *r = calloc(1, sizeof *r);
    if (r == NULL) return NULL;
    fmu_base_init(&r->base, s);
    r->resources = strdup(s->resources ? s->resources : ".");
    if (r->resources != NULL) { /* FMI 3.0's resourcePath ends with a separator */
        size_t n = strlen(r->resources);
        while (n > 1 && (r->resources[n - 1] == '/' || r->resources[n - 1] == '\\')) r->resources[--n] = '\0';
    }
    /* The FMU is this player and the road in its resources, and its GUID is theirs: build.py and
     * `harness road-fmu` write it into resources/guid.txt with each road, the binary unchanged. */
    char path[4096];
    snprintf(path, sizeof path, "%s/guid.txt", r->resources ? r->resources : ".");
    char *guid = read_file(path);
    if (guid != NULL) guid[strcspn(guid, "\r\n")] = '\0';
    int refused = fmu_instantiate_refused(&r->base, s, guid ? guid : MODEL_GUID);
    free(guid);
    if (!refused && live_add(r) == 0) {
        snprintf(path, sizeof path, "%s/road.txt", r->resources ? r->resources : ".");
        r->description = read_file(path);
        if (r->description == NULL) r->description = strdup("");
        char *end = r->description + strlen(r->description);
        while (end > r->description && isspace((unsigned char)end[-1])) *--end = '\0';
        model_defaults(r);
        return r;
    }
    free(r->resources);
    free(r->base.name);
    free(r);
    return NULL;
}

/* `call`: the face's FreeInstance, named in the line of a free of no live instance. */
static void road_free(Road *r, const char *call)
{
    if (r == NULL || !live_remove(r, call)) return;
    free(r->x);
    free(r->line);
    free(r->left);
    free(r->right);
    free(r->crossfall_track);
    free(r->curvature);
    free(r->profile);
    free(r->resources);
    free(r->description);
    free(r->base.name);
    free(r);
}

static FmuStatus refuse_fixed(Road *r, const char *call, const char *name)
{
    fmu_log(&r->base, FMU_ERROR,
        "%s: FixedParameterError: parameter '%s' is fixed and cannot be changed after"
        " initialisation; the instance goes on with its old value",
        call, name);
    return FMU_ERROR;
}

static FmuStatus road_set_real(Road *r, const char *call, const FmuRef vr[], size_t nvr, const double value[])
{
    if (fmu_null_arrays(&r->base, call, nvr, vr, value)) return FMU_ERROR;
    if (fmu_out_of_state(&r->base, CALL_SET, call)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (fmu_sets_time(&r->base, call, vr[i])) return FMU_ERROR;
        if (vr[i] != VR_speed && vr[i] != VR_crossfall) {
            fmu_log(&r->base, FMU_ERROR, "%s: ValueError: value reference %u is not a " REAL " parameter", call, vr[i]);
            return FMU_ERROR;
        }
        if (r->base.phase == STEPPING) return refuse_fixed(r, call, vr[i] == VR_speed ? "speed" : "crossfall");
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_speed) r->speed = value[i];
        else r->crossfall = value[i];
    }
    r->loaded = 0;
    return FMU_OK;
}

/* The place of an output in Road.outputs, or -1 for a value reference that is no output. */
static int output_index(FmuRef vr)
{
    static const FmuRef OUTPUTS[5] = {VR_road_left, VR_road_right, VR_x_front, VR_road_crossfall, VR_road_curvature};
    for (int k = 0; k < 5; k++)
        if (vr == OUTPUTS[k]) return k;
    return -1;
}

static FmuStatus road_get_real(Road *r, const char *call, const FmuRef vr[], size_t nvr, double value[])
{
    if (fmu_null_arrays(&r->base, call, nvr, vr, value)) return FMU_ERROR;
    if (fmu_out_of_state(&r->base, CALL_GET, call)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        int output = output_index(vr[i]);
        if (output >= 0) {
            char error[2048];
            if (model_prepare(r, error, sizeof error) != 0) {
                fmu_log(&r->base, FMU_ERROR, "%s: %s", call, error);
                return FMU_ERROR;
            }
            value[i] = r->outputs[output];
        } else if (vr[i] == VR_speed) {
            value[i] = r->speed;
        } else if (vr[i] == VR_crossfall) {
            value[i] = r->crossfall;
        } else if (!fmu_time_value(&r->base, vr[i], &value[i])) {
            fmu_log(&r->base, FMU_ERROR, "%s: ValueError: value reference %u is not a " REAL, call, vr[i]);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}

static FmuStatus road_set_string(Road *r, const char *call, const FmuRef vr[], size_t nvr, const char *const value[])
{
    if (fmu_null_arrays(&r->base, call, nvr, vr, value)) return FMU_ERROR;
    if (fmu_out_of_state(&r->base, CALL_SET, call)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] != VR_profile) {
            fmu_log(&r->base, FMU_ERROR, "%s: ValueError: value reference %u is not a String parameter", call, vr[i]);
            return FMU_ERROR;
        }
        if (r->base.phase == STEPPING) return refuse_fixed(r, call, "profile");
    }
    for (size_t i = 0; i < nvr; i++) {
        free(r->profile);
        r->profile = strdup(value[i] ? value[i] : "");
    }
    r->loaded = 0;
    return FMU_OK;
}

static FmuStatus road_get_string(Road *r, const char *call, const FmuRef vr[], size_t nvr, const char *value[])
{
    if (fmu_null_arrays(&r->base, call, nvr, vr, value)) return FMU_ERROR;
    if (fmu_out_of_state(&r->base, CALL_GET, call)) return FMU_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == VR_profile) value[i] = r->profile;
        else if (vr[i] == VR_road) value[i] = r->description;
        else {
            fmu_log(&r->base, FMU_ERROR, "%s: ValueError: value reference %u is not a String", call, vr[i]);
            return FMU_ERROR;
        }
    }
    return FMU_OK;
}

static FmuStatus road_do_step(Road *r, const char *call, double time, double h)
{
    char a[64], b[64], t[64], words[256];
    if (fmu_out_of_state(&r->base, CALL_DO_STEP, call)) return FMU_ERROR;
    if (fmu_step_time_refused(&r->base, call, time)) return FMU_ERROR;
    if (!(isfinite(h) && h > 0.0)) { /* docs/fmi.md */
        fmu_log(&r->base, FMU_ERROR, "%s: ValueError: communication step must be a finite number > 0 s, got %s", call,
            repr(a, sizeof a, h));
        return FMU_ERROR;
    }
    double end = time + h;
    if (heights_at(r, end) != 0) {
        past_the_end_words(r, words, sizeof words);
        fmu_log(&r->base, FMU_ERROR,
            "%s: the step to t = %s s is %s (x_front = %s m, beyond the last station %s m); the step is"
            " refused, outputs hold their last values",
            call, repr(t, sizeof t, end), words, repr(a, sizeof a, front_station(r, end)),
            repr(b, sizeof b, r->x[r->n - 1]));
        return FMU_ERROR;
    }
    r->base.last_successful_time = end;
    return FMU_OK;
}

/* Every entry point's first check: the instance is live (live_instances.h). */
#define ROAD(c, failed) Road *r = (Road *)(c); if (!live_check(r, __func__)) return failed

#ifdef FMU_FMI3

/* ----- the FMI 3.0 face ---------------------------------------------------------------------- */

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
    fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    (void)visible, (void)eventModeUsed, (void)earlyReturnAllowed;
    (void)requiredIntermediateVariables, (void)nRequiredIntermediateVariables, (void)intermediateUpdate;
    FmuSetup s = fmi3_setup("fmi3InstantiateCoSimulation", instanceName, instantiationToken, resourcePath, loggingOn,
        instanceEnvironment, logMessage);
    return road_instantiate(&s);
}

void fmi3FreeInstance(fmi3Instance c) { road_free(c, __func__); }

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 value[],
    size_t nValues)
{
    ROAD(c, fmi3Error);
    if (fmi3_not_scalar(&r->base, "fmi3SetFloat64", nvr, nValues)) return fmi3Error;
    return (fmi3Status)road_set_real(r, "fmi3SetFloat64", vr, nvr, value);
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 value[],
    size_t nValues)
{
    ROAD(c, fmi3Error);
    if (fmi3_not_scalar(&r->base, "fmi3GetFloat64", nvr, nValues)) return fmi3Error;
    return (fmi3Status)road_get_real(r, "fmi3GetFloat64", vr, nvr, value);
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const fmi3String value[],
    size_t nValues)
{
    ROAD(c, fmi3Error);
    if (fmi3_not_scalar(&r->base, "fmi3SetString", nvr, nValues)) return fmi3Error;
    return (fmi3Status)road_set_string(r, "fmi3SetString", vr, nvr, value);
}

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, fmi3String value[],
    size_t nValues)
{
    ROAD(c, fmi3Error);
    if (fmi3_not_scalar(&r->base, "fmi3GetString", nvr, nValues)) return fmi3Error;
    return (fmi3Status)road_get_string(r, "fmi3GetString", vr, nvr, value);
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
    fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
    fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ROAD(c, fmi3Error);
    FmuStatus status = road_do_step(r, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    fmi3_step_results(&r->base, eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime);
    return (fmi3Status)status;
}

#else

/* ----- the FMI 2.0 face ---------------------------------------------------------------------- */

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
    fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions, fmi2Boolean visible,
    fmi2Boolean loggingOn)
{
    (void)visible;
    char *resources = fmuResourceLocation ? resource_path(fmuResourceLocation) : NULL;
    FmuSetup s = fmi2_setup(instanceName, fmuType, fmuGUID, resources, functions, loggingOn);
    Road *r = road_instantiate(&s);
    free(resources);
    return r;
}

void fmi2FreeInstance(fmi2Component c) { road_free(c, __func__); }

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    ROAD(c, fmi2Error);
    return (fmi2Status)road_set_real(r, "fmi2SetReal", vr, nvr, value);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    ROAD(c, fmi2Error);
    return (fmi2Status)road_get_real(r, "fmi2GetReal", vr, nvr, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    ROAD(c, fmi2Error);
    return (fmi2Status)road_set_string(r, "fmi2SetString", vr, nvr, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    ROAD(c, fmi2Error);
    return (fmi2Status)road_get_string(r, "fmi2GetString", vr, nvr, value);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
    fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ROAD(c, fmi2Error);
    return (fmi2Status)road_do_step(r, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

#endif /* FMU_FMI3 */
