/* Types and constants shared by the sort kernels.
 *
 * Cell and face indices are int (32-bit): meshes up to 2^29 cells, since a
 * face owner is packed as (cell << 2) | slot.  Per-cell tables are (m, 4)
 * row-major: entry 4*c + j refers to face slot j of cell c, the face
 * opposite vertex j.
 *
 *   nbr[4c+j]   neighbour cell across slot j, or -1 on the boundary
 *   cface[4c+j] (face << 1) | side, side 0 when c is the face's cell a
 *               (its owner), 1 when c is cell b; -1 on the boundary
 *   cell[c]     per-view search word (below): in-degree and successor mask
 *   dec[f]      per-view decision of interior face f (char):
 *               +1 edge a -> b (a in front), -1 edge b -> a, 0 no edge
 */
#ifdef HAVE_FP64
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real64;
#else
typedef float real64;
#endif

/* The per-cell search word, the face decisions and the rounding bounds come
 * from the host's one table (tetsprite.sorter.constants) as -D options:
 *   COUNT_MASK, SUCC_SHIFT, RELEASED_COUNT   in-degree | successor mask << 28;
 *                                            a released cell's count
 *   DEC_NONE, DEC_AB, DEC_BA, DEC_UNDECIDED  face decisions
 *   GAMMA32, GAMMA64                         relative rounding bounds
 *   FACE_VERTS_INIT                          outward face vertex triples
 *   LEVEL_MARGIN, ST_*, STATUS_*             the search state (bfs_state.h) */
#if !defined(COUNT_MASK) || !defined(SUCC_SHIFT) || !defined(RELEASED_COUNT) || \
    !defined(DEC_NONE) || !defined(DEC_AB) || !defined(DEC_BA) || !defined(DEC_UNDECIDED) || \
    !defined(GAMMA32) || !defined(GAMMA64) || !defined(FACE_VERTS_INIT) || !defined(LEVEL_MARGIN)
#error "build with tetsprite.sorter.constants.kernel_defines() as -D options"
#endif
