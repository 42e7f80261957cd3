//! deepcloth-systems: the bevy_ecs runtime around the `deepcloth` core, and the `deepcloth`
//! command-line tool (`src/main.rs`, subcommands in `src/cli/`).

pub mod cli;
