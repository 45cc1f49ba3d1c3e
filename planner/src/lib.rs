//! Ego plan candidates, task utilities, decisions and metrics.
