//! Prefiltering speed. Run with `cargo bench -p relume-prefilter`.
fn main() {
    divan::main();
}
