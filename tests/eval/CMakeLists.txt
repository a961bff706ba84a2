perennial_add_test(eval_trajectory SOURCES trajectory_test.cc LINK perennial::eval)
perennial_add_test(eval_trajectory_metrics SOURCES trajectory_metrics_test.cc LINK perennial::eval)
# Drives `perennial traj ape|rpe` on the shared trajectories.
perennial_add_test(eval_trajectory_cli SOURCES trajectory_cli_test.cc
                   LINK nlohmann_json::nlohmann_json)
add_dependencies(test_eval_trajectory_cli perennial)
