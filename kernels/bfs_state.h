/* Layout of the BFS state block shared by the host and kernel 3. */
#define ST_HEAD 0        /* next position of the order to claim            */
#define ST_TAIL 1        /* number of cells appended to the order          */
#define ST_DONE 2        /* number of cells whose successors were expanded */
#define ST_LEVEL_END 3   /* end of the level being expanded                */
#define ST_NLEVELS 4     /* level boundaries recorded in levels[1 ..]      */
#define ST_STATUS 5      /* 0 running/finished, 1 level buffer full        */
#define ST_LEVEL_CAP 6   /* capacity of levels[] (entries)                 */
#define ST_WORKERS 7     /* workers that joined (diagnostics)              */
#define ST_SIZE 8

#define STATUS_OK 0
#define STATUS_LEVELS_FULL 1
