//! The `inbetween` command line: parses arguments, runs one subcommand, maps errors to exit
//! codes (2 for input the user can fix, 1 for internal failures). All real work lives in the
//! library; `cli/` only turns flags into calls.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    cli::init_logging(args.verbose);
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(inbetween::error::exit_code_for(&err) as u8)
        }
    }
}
