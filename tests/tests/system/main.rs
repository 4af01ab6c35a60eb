//! The workspace-level tests in one binary (one link instead of one per file): processes over
//! real shared memory, the CLI as users run it, the whole system end to end, the repository.

mod arm_cli;
mod arm_service;
mod autonomous_run;
mod capture_replay;
mod capture_sim;
mod cli;
mod dead_node;
mod grasp_cli;
mod grasp_real_objects;
mod grasp_service;
mod latency_status;
mod mesh_cli;
mod perception_service;
mod pictures;
mod record_replay;
mod register_cli;
mod repository;
mod schunk_sim;
mod systemd_units;
