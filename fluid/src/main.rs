//! The `fluid` executable: a thin command line over the `fluid` library.
fn main() {
    eprintln!("fluid: not yet implemented");
    std::process::exit(2);
}
