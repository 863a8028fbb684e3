//! The `kinkseg` binary: parses the command line and hands each subcommand to the library.
//! Errors print with their cause chain and exit with code 1 (2 for usage errors, from clap).

use clap::Parser;

fn main() {
    let cli = kinkseg::cli::Cli::parse();
    if let Err(err) = kinkseg::cli::run(cli) {
        eprintln!("error: {err}");
        for cause in err.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        std::process::exit(1);
    }
}
