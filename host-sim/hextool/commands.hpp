// hextool subcommands: each takes the arguments after its name and returns the exit code
// (0 ok, 2 bad input with one line on stderr). main.cpp dispatches on the first argument.
#pragma once

namespace sim::hextool {
int cmdGeometry(int argc, char** argv);
int cmdIk(int argc, char** argv);
int cmdFk(int argc, char** argv);
int cmdSky(int argc, char** argv);
int cmdWorkspace(int argc, char** argv);
int cmdCorrections(int argc, char** argv);
}  // namespace sim::hextool
