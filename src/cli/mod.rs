//! One module per command, each a clap definition turned into the crate's options and a call.

pub mod bench;
pub mod emulate;
pub mod export;
pub mod identify;
pub mod plan;
pub mod process;
pub mod replay;
pub mod report;
pub mod run;
pub mod sim;
pub mod tune;

use furrow_control::config::ControllerKind;
use furrow_runtime::clock::ClockMode;

/// `--clock lockstep|realtime`.
pub fn clock_arg() -> impl clap::builder::TypedValueParser<Value = ClockMode> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(ClockMode::ALL.map(ClockMode::name)).map(|s| {
        // The parser admits only the names above.
        ClockMode::from_name(&s).unwrap_or(ClockMode::Lockstep)
    })
}

/// `--compare a,b,c`: the laws to run one after the other on the same scenario.
pub fn controllers(list: &str) -> anyhow::Result<Vec<ControllerKind>> {
    list.split(',')
        .map(|n| {
            ControllerKind::from_name(n.trim()).ok_or_else(|| {
                let all: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.name()).collect();
                anyhow::anyhow!(
                    "--compare: unknown controller {:?}; choose from {}",
                    n.trim(),
                    all.join(", ")
                )
            })
        })
        .collect()
}
