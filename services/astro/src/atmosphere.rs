//! TODO(owner): module atmosphere.
