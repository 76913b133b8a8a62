/* icount's client request (host-sim/icount/icount.c): the guest instructions executed so far, 0 when the
 * program does not run under `valgrind --tool=icount` (and always 0 where Valgrind's header is missing
 * or the build is not x86-64). Usable from C and C++. */
#ifndef HEXAPOD_ICOUNT_H
#define HEXAPOD_ICOUNT_H
#if defined(__x86_64__) && defined(__has_include)
#if __has_include(<valgrind/valgrind.h>)
#include <valgrind/valgrind.h>
#define ICOUNT_HAVE_VALGRIND 1
#endif
#endif

#ifdef ICOUNT_HAVE_VALGRIND
#define ICOUNT_READ (VG_USERREQ_TOOL_BASE('I', 'C') + 1)
#define ICOUNT_NOW() ((unsigned long long)VALGRIND_DO_CLIENT_REQUEST_EXPR(0, ICOUNT_READ, 0, 0, 0, 0, 0))
#else
#define ICOUNT_NOW() 0ULL
#endif

#endif
