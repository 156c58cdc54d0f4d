/* The extra successors of the search (the exact mode's boundary edges) on
 * the device, in a form whose per-view cost follows their number k, not the
 * number of cells m (tetsprite.sorter.nonconvex.ExtraEdges, uploaded by
 * BfsBuffers.set_extra in one copy):
 *   xlist (3k,) int    [xsrc | xsucc | xdst], each of length nx = k:
 *                      xsrc the sources ascending, xsucc the target of each
 *                      edge of xsrc, xdst the targets ascending
 *   xflag (m,) uchar   1 for a cell with extra successors, else 0; written
 *                      by kernel 2 for every cell (or by BfsBuffers.upload)
 * nx == 0 means none: xlist and xflag are then not read.
 */
#ifndef TETSPRITE_EXTRA_H
#define TETSPRITE_EXTRA_H

/* The first index e in [0, n) with xs[e] >= c, n when there is none
 * (xs ascending). */
inline int extra_first(__global const int *xs, const int n, const int c)
{
    int lo = 0, hi = n;
    while (lo < hi) {
        int mid = (lo + hi) >> 1;
        if (xs[mid] < c)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

#endif
