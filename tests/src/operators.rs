//! The Porter-Duff operators beside their names and tiny-skia's blend modes, for the compositing
//! tests and the compositor bench.

use tessel_core::composite::Operator;
use tiny_skia::BlendMode;

/// Every operator, its name in the F/G table and its tiny-skia blend mode.
pub const OPERATORS: [(Operator, &str, BlendMode); 7] = [
    (Operator::Over, "over", BlendMode::SourceOver),
    (Operator::In, "in", BlendMode::SourceIn),
    (Operator::Out, "out", BlendMode::SourceOut),
    (Operator::Atop, "atop", BlendMode::SourceAtop),
    (Operator::Xor, "xor", BlendMode::Xor),
    (Operator::Clear, "clear", BlendMode::Clear),
    (Operator::Set, "set", BlendMode::Source),
];
