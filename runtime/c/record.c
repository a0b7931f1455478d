/* The sample recorder of every compiled loop: at most cap samples, thinned evenly. */
#include <string.h>
#include "nav.h"

long nav_record_slot(nav_record *r, double t, int force)
{
    if (r->cap < 2 || (force && r->count > 0 && r->t[r->count - 1] == t)) return -1;
    if (!force && (r->seen++ % r->stride) != 0) return -1;
    if (r->count == r->cap) {              /* full: keep every other sample, halve the rate */
        for (long i = 1; i < r->cap / 2; ++i) {
            r->t[i] = r->t[2 * i];
            for (int c = 0; c < r->channels; ++c) {
                size_t w = (size_t)r->width[c];
                memcpy(r->channel[c] + w * i, r->channel[c] + 2 * w * i, w * sizeof(double));
            }
        }
        r->count = r->cap / 2;
        r->stride *= 2;
    }
    r->t[r->count] = t;
    return r->count++;
}
