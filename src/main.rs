//! The `kinkseg` binary: parses the command line and hands each subcommand to the library.
//! Errors print with their cause chain and exit with code 1 (2 for usage errors, from clap).

use clap::Parser;

fn main() {
    // A reader that goes away (`kinkseg simulate --list | head -1`) ends the output: exit
    // quietly instead of printing the panic of a failed `println!`.
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.contains("failed printing to stdout") && msg.contains("Broken pipe") {
            std::process::exit(0);
        }
        default(info)
    }));
    let cli = kinkseg::cli::Cli::parse();
    if let Err(err) = kinkseg::cli::run(cli) {
        eprintln!("error: {err}");
        for cause in err.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        std::process::exit(1);
    }
}
