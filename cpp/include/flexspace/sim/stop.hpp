// A process-wide stop request for the long C++ loops (ClosedLoop::run, run_batch): a signal
// handler (the Python binding installs one for SIGINT around a run) or another thread calls
// request_stop(); the loops poll stop_requested() every kStopPollSteps steps, stop, keep what
// they computed and report Status::kInterrupted. A lock-free atomic, so request_stop() is
// async-signal-safe.
#pragma once

namespace flexspace {

//! Steps between two polls of the stop request (about 1 ms of a paper-scenario run).
inline constexpr int kStopPollSteps = 256;

void request_stop() noexcept;
void clear_stop_request() noexcept;
bool stop_requested() noexcept;

}  // namespace flexspace
