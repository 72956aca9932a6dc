// The firmware image: the scenario over semihosting; startup.cpp turns main's result into the
// emulator's exit code.
#include "scenario.hpp"
#include "semihosting.hpp"

int main() { return fw::run_scenario(fw::semihosting::write0); }
