//! The candle motion predictor (TIP/TAP), its losses, training and checkpoints.
