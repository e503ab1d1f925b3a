#include "cli/commands.h"

int main(int argc, char** argv) { return caustic::cli::run(argc, argv); }
