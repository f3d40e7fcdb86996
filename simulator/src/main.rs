//! `xcell-sim`: see [`simulator::app`].

fn main() -> std::process::ExitCode {
    simulator::app::main_from(std::env::args_os())
}
