/* The BFS state block shared by the host and kernel 3 (int32 entries).
 * Each counter the workers write has a 64-byte cache line of its own, so that
 * a worker waiting on one does not steal the line another is updating.  The
 * offsets come from tetsprite.sorter.constants as -D options:
 *   ST_HEAD       next position of the order to claim
 *   ST_TAIL       number of cells appended to the order
 *   ST_DONE       number of cells whose successors were expanded
 *   ST_LEVEL_END  end of the level being expanded
 *   ST_NLEVELS    level boundaries recorded in levels[1 ..]
 *   ST_STATUS     STATUS_OK running or finished, STATUS_LEVELS_FULL
 *   ST_LEVEL_CAP  capacity of levels[] (entries)
 *   ST_WORKERS    workers that joined (diagnostics)
 *   ST_SIZE       entries in the block */
#if !defined(ST_HEAD) || !defined(ST_TAIL) || !defined(ST_DONE) || !defined(ST_LEVEL_END) || \
    !defined(ST_NLEVELS) || !defined(ST_STATUS) || !defined(ST_LEVEL_CAP) || \
    !defined(ST_WORKERS) || !defined(ST_SIZE) || !defined(STATUS_OK) || !defined(STATUS_LEVELS_FULL)
#error "build with tetsprite.sorter.constants.kernel_defines() as -D options"
#endif
