fn main() {
    std::process::exit(veach::cli::main());
}
