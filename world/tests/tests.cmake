# The shipped-model test reads the NDF test weights with the neural tests' helpers.
target_include_directories(world_ndf_model_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/neural)
