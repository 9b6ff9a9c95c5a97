//! The `solid` executable: a thin command line over the `solid` library.
fn main() {
    eprintln!("solid: not yet implemented");
    std::process::exit(2);
}
