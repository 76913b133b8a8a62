// Subcommand registry of the host programs (hextool, hexsim): each command file registers itself with
// a static CliRegistrar, so adding a command is adding a file to the program's folder.
#pragma once
#include <vector>

namespace sim {

struct CliCommand {
    const char* name;
    int (*fn)(int argc, char** argv);  // arguments after the command name; returns the exit code
    const char* help;                  // one line: "name ARGS: what it does"
};

class CliRegistry {
public:
    void add(const CliCommand& c) { m_cmds.push_back(c); }
    // Runs argv[1] (or `fallback` when argc < 2 and fallback is set). Unknown commands exit 2.
    int dispatch(const char* program, int argc, char** argv, const char* fallback = nullptr) const;
    void usage(const char* program) const;
private:
    std::vector<CliCommand> m_cmds;
};

CliRegistry& hextoolCommands();
CliRegistry& hexsimCommands();

// A whole argument as a finite decimal number (nothing left over, no overflow, no NaN or inf).
bool parseNumber(const char* s, double& v);

struct CliRegistrar {
    CliRegistrar(CliRegistry& r, const CliCommand& c) { r.add(c); }
};

}  // namespace sim
