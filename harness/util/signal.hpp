#pragma once
// Cooperative interruption: SIGINT/SIGTERM set a flag that long loops poll between units of work
// (frames, runs, search nodes), so completed work is kept and nothing is left half written.
namespace adequa {

void install_interrupt_handlers();
bool interrupt_requested();
void request_interrupt();  // for tests
void clear_interrupt();    // for tests
// Throws Interrupted when an interrupt was requested.
void check_interrupt();

}  // namespace adequa
