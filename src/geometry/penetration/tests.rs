//! Unit tests of the penetration depth; the property runs against the oracle are in
//! `tests/penetration_vs_oracle.rs`.
