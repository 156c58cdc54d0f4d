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

/* Per-cell search word: in-degree still to come in the low 28 bits, the
 * successor mask (bit j: the neighbour across slot j is behind) in the top 4.
 * A cell released to break a cycle gets the count RELEASED_COUNT, which its
 * remaining predecessors can never bring down to zero. */
#define COUNT_MASK 0x0FFFFFFFu
#define SUCC_SHIFT 28
#define RELEASED_COUNT 0x04000000u

#define DEC_NONE 0
#define DEC_AB 1
#define DEC_BA (-1)
#define DEC_UNDECIDED 2
