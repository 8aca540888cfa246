//! `stmc watch`: the parts that return data (the binary renders diagnostics and runs
//! the loop, `src/cli/watch.rs`). [`inputs`]: every file a build of a program read;
//! [`watcher`]: waits until one of them changes on disk; [`server`]: the local
//! preview page and the outputs it shows.

pub mod inputs;
pub mod server;
pub mod watcher;
