# Generator of src/render/glass_albedo_table.cpp (run by hand; see the file's header).
add_executable(make_glass_albedo_table make_glass_albedo_table.cpp)
target_link_libraries(make_glass_albedo_table PRIVATE lr_render lr_warnings)
# Benchmark helper: shards 2..N from shard 1 (scripts/bench_distributed.py, the merge of 64 4K shards).
add_executable(copy_shard copy_shard.cpp)
target_link_libraries(copy_shard PRIVATE lr_app lr_warnings)
