// Correction sets: everything the PTC loads into the ACU (pitch polynomials, sensor positions,
// reference angles, refraction constants, OT tilts, model coefficients, the IT), the parser of the
// versioned text format (docs/corrections.md) and the double buffer swapped between ticks.
#pragma once
#include <atomic>
#include <cstddef>
#include "corrections/jack.hpp"
#include "corrections/telescope.hpp"

namespace corr {

constexpr int kFormatVersion = 1;
// The bounded reader's limits for a correction file (textio/text_check.hpp): the full-size IT at
// %.17g is about 1.5 MB; the cap leaves room for comments and sparse layouts, and keeps a load
// bounded in memory and time.
constexpr std::size_t kMaxFileBytes = 96000000;
constexpr std::size_t kMaxLineBytes = 4096;

// Fixed size (sizeof 237 448 B, 236 304 B of it the IT): keep instances static, never on a small stack.
struct CorrectionSet {
    int version = kFormatVersion;
    char label[64] = {};     // free text from the file's `label` line
    Switches defaults;       // mode and enable bits the file asks for
    JackParams jack;
    TelescopeParams telescope;
};

struct ParseError {
    int line = 0;  // 1-based; the last line for a truncated file
    char reason[160] = {};
};

// Parses `size` bytes of text. On success `out` is replaced; on any error it is left untouched and
// `err` gives the line and the reason. No heap; about 13 kB of stack.
bool parseCorrectionSet(const char* text, std::size_t size, CorrectionSet& out, ParseError& err);

// Writes `s` in the text format (%.17g: parsing it back gives the same set). Returns the length
// (excluding the NUL), or 0 if `size` is too small. The full-size IT needs about 1.5 MB.
std::size_t formatCorrectionSet(const CorrectionSet& s, char* buf, std::size_t size);

// Two sets: the loop reads active(); a loader (off the loop) parses into the inactive one obtained
// from beginLoad(), then publish()es it; the loop calls swapIfPending() between ticks. One loader
// thread and one loop thread.
class CorrectionBuffer {
public:
    CorrectionBuffer() = default;
    CorrectionBuffer(const CorrectionBuffer&) = delete;
    CorrectionBuffer& operator=(const CorrectionBuffer&) = delete;

    const CorrectionSet& active() const { return m_sets[m_active.load(std::memory_order_acquire)]; }
    // The inactive set to fill, or nullptr while a published set still waits for its swap.
    CorrectionSet* beginLoad();
    // Marks the inactive set ready; the next swapIfPending() makes it active.
    void publish();
    // Loop side, between ticks: true if a new set became active.
    bool swapIfPending();
    // Parses text into the inactive set and publishes it; false (nothing published) on a bad file
    // or while a swap is pending (err.line 0).
    bool load(const char* text, std::size_t size, ParseError& err);
    unsigned generation() const { return m_generation.load(std::memory_order_acquire); }

private:
    CorrectionSet m_sets[2];
    std::atomic<int> m_active{0};
    std::atomic<bool> m_pending{false};
    std::atomic<unsigned> m_generation{0};
};

}  // namespace corr
