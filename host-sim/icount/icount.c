/* icount: a Valgrind tool that counts the guest instructions executed and hands the running count to the
 * program through a client request (ICOUNT_READ, host-sim/icount/icount.h), so that the program itself
 * takes the difference around the code it measures (hexsim: fw::Controller::runTick, one count a tick).
 * The count is exact and deterministic: every instruction of a superblock is added once it has executed,
 * flushed before each side exit and at the end (the way Lackey's --basic-counts does). Built against
 * Debian's valgrind package (its tool headers and libcoregrind/libvex), mk/perf.mk. */
#include "pub_tool_basics.h"
#include "pub_tool_tooliface.h"
#include "pub_tool_libcassert.h"
#include "pub_tool_libcprint.h"
#include "pub_tool_machine.h"


#include "icount.h"

static ULong g_count = 0;

static VG_REGPARM(1) void ic_add(HWord n) { g_count += n; }

static void flush(IRSB* sb, Int n) {
    if (n == 0) return;
    IRDirty* d = unsafeIRDirty_0_N(1, "ic_add", VG_(fnptr_to_fnentry)(&ic_add), mkIRExprVec_1(mkIRExpr_HWord((HWord)n)));
    addStmtToIRSB(sb, IRStmt_Dirty(d));
}

static IRSB* ic_instrument(VgCallbackClosure* closure, IRSB* in, const VexGuestLayout* layout,
                           const VexGuestExtents* vge, const VexArchInfo* arch, IRType gWordTy, IRType hWordTy) {
    (void)closure; (void)layout; (void)vge; (void)arch; (void)hWordTy;
    if (gWordTy != hWordTy) VG_(tool_panic)("host/guest word size mismatch");
    IRSB* out = deepCopyIRSBExceptStmts(in);
    Int i = 0, n = 0;
    for (; i < in->stmts_used && in->stmts[i]->tag != Ist_IMark; ++i) addStmtToIRSB(out, in->stmts[i]);
    for (; i < in->stmts_used; ++i) {
        IRStmt* st = in->stmts[i];
        if (!st || st->tag == Ist_NoOp) continue;
        if (st->tag == Ist_IMark) ++n;
        if (st->tag == Ist_Exit) { flush(out, n); n = 0; }
        addStmtToIRSB(out, st);
    }
    flush(out, n);
    return out;
}

static Bool ic_client_request(ThreadId tid, UWord* arg, UWord* ret) {
    (void)tid;
    if (arg[0] != ICOUNT_READ) return False;
    *ret = (UWord)g_count;
    return True;
}

static void ic_post_clo_init(void) {}
static void ic_fini(Int exitcode) {
    (void)exitcode;
    VG_(umsg)("icount: %llu guest instructions\n", g_count);
}

static void ic_pre_clo_init(void) {
    VG_(details_name)("icount");
    VG_(details_version)(NULL);
    VG_(details_description)("guest instruction counter read by client request");
    VG_(details_copyright_author)("hexapod mount controller project");
    VG_(details_bug_reports_to)("the project's issues");
    VG_(details_avg_translation_sizeB)(200);
    VG_(basic_tool_funcs)(ic_post_clo_init, ic_instrument, ic_fini);
    VG_(needs_client_requests)(ic_client_request);
}

VG_DETERMINE_INTERFACE_VERSION(ic_pre_clo_init)
