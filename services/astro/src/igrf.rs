//! TODO(owner): module igrf.
