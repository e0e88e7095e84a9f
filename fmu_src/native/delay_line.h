/*
 * The delay line of vehicle_fmi/road_delay.py in C: the piecewise-constant history of the
 * (left, right) road heights under the first axle, read back with an axle's delay and cut into
 * the constant pieces of a step. Used by two_axle_vehicle.h (one delayed axle) and
 * multiaxle_native.c (one line per delayed axle). Needs SWITCH_SNAP (the generated header).
 */
#ifndef NATIVE_DELAY_LINE_H
#define NATIVE_DELAY_LINE_H

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    double end, left, right; /* offset from the step's start where the piece ends [s] */
} Piece;

typedef struct {
    double *start, *left, *right;
    size_t count, capacity, cursor;
    double delay_s;
    Piece *pieces; /* the pieces of the last step */
    size_t pieces_capacity;
} DelayLine;

static int delay_reserve(DelayLine *d, size_t count)
{
    if (count <= d->capacity) return 0;
    size_t capacity = d->capacity ? 2 * d->capacity : 1024;
    while (capacity < count) capacity *= 2;
    double *s = realloc(d->start, capacity * sizeof(double));
    if (s) d->start = s;
    double *l = realloc(d->left, capacity * sizeof(double));
    if (l) d->left = l;
    double *r = realloc(d->right, capacity * sizeof(double));
    if (r) d->right = r;
    if (!s || !l || !r) return -1;
    d->capacity = capacity;
    return 0;
}

static int delay_start(DelayLine *d, double delay_s, double left, double right)
{
    d->delay_s = delay_s;
    d->count = 0;
    d->cursor = 0;
    if (delay_reserve(d, 1) != 0) return -1;
    d->start[0] = -INFINITY;
    d->left[0] = left;
    d->right[0] = right;
    d->count = 1;
    return 0;
}

static void delay_free(DelayLine *d)
{
    free(d->start);
    free(d->left);
    free(d->right);
    free(d->pieces);
}

static int add_piece(DelayLine *d, size_t n, Piece piece)
{
    if (n >= d->pieces_capacity) {
        size_t capacity = d->pieces_capacity ? 2 * d->pieces_capacity : 16;
        Piece *grown = realloc(d->pieces, capacity * sizeof(Piece));
        if (grown == NULL) return -1;
        d->pieces = grown;
        d->pieces_capacity = capacity;
    }
    d->pieces[n] = piece;
    return 0;
}

/* Record (left, right) from time_s on; cut the delayed window of the step into d->pieces and
 * return their number (-1: out of memory). */
static int delay_advance(DelayLine *d, double time_s, double step_s, double left, double right)
{
    if (time_s <= d->start[d->count - 1]) {
        while (d->count > 1 && d->start[d->count - 1] >= time_s) d->count--;
        if (d->cursor > d->count - 1) d->cursor = d->count - 1;
    }
    if (delay_reserve(d, d->count + 1) != 0) return -1;
    d->start[d->count] = time_s;
    d->left[d->count] = left;
    d->right[d->count] = right;
    d->count++;
    double start = time_s - d->delay_s, end = start + step_s;
    size_t last = d->count - 1, cursor = d->cursor;
    while (cursor < last && d->start[cursor + 1] <= start) cursor++;
    d->cursor = cursor;
    double tolerance = SWITCH_SNAP * step_s; /* vehicle_fmi/road_delay.py */
    int n = 0;
    size_t k = cursor;
    while (k < last && d->start[k + 1] < end - tolerance) {
        double boundary = d->start[k + 1] - start;
        if (boundary > tolerance) {
            if (add_piece(d, n, (Piece){boundary, d->left[k], d->right[k]}) != 0) return -1;
            n++;
        }
        k++;
    }
    if (add_piece(d, n, (Piece){step_s, d->left[k], d->right[k]}) != 0) return -1;
    n++;
    if (cursor > 4096) { /* forget what the delayed window has passed */
        size_t keep = d->count - cursor;
        memmove(d->start, d->start + cursor, keep * sizeof(double));
        memmove(d->left, d->left + cursor, keep * sizeof(double));
        memmove(d->right, d->right + cursor, keep * sizeof(double));
        d->count = keep;
        d->cursor = 0;
    }
    return n;
}

#endif
