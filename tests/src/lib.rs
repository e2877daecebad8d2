//! System tests: spawn the real binaries.
