//! TODO(owner): module time.
