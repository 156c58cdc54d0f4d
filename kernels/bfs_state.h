/* Layout of the BFS state block shared by the host and kernel 3.  Each
 * counter the workers write has a 64-byte cache line of its own, so that a
 * worker waiting on one does not steal the line another is updating. */
#define ST_HEAD 0        /* next position of the order to claim            */
#define ST_TAIL 16       /* number of cells appended to the order          */
#define ST_DONE 32       /* number of cells whose successors were expanded */
#define ST_LEVEL_END 48  /* end of the level being expanded                */
#define ST_NLEVELS 64    /* level boundaries recorded in levels[1 ..]      */
#define ST_STATUS 80     /* 0 running/finished, 1 level buffer full        */
#define ST_LEVEL_CAP 81  /* capacity of levels[] (entries)                 */
#define ST_WORKERS 96    /* workers that joined (diagnostics)              */
#define ST_SIZE 112

#define STATUS_OK 0
#define STATUS_LEVELS_FULL 1
