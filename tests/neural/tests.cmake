# Extra registrations of the neural part: the converter round trip and the training script's oracle check (need
# /usr/bin/python3 with torch) and a
# short libFuzzer run of the safetensors reader (needs clang).
find_program(NODTAMP_TORCH_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NODTAMP_TORCH_PYTHON)
  execute_process(COMMAND ${NODTAMP_TORCH_PYTHON} -c "import torch" RESULT_VARIABLE nodtamp_torch_missing
                  OUTPUT_QUIET ERROR_QUIET)
  if(nodtamp_torch_missing EQUAL 0)
    add_test(NAME neural_converter_roundtrip
             COMMAND ${NODTAMP_TORCH_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/converter_roundtrip.py ${PROJECT_SOURCE_DIR}
                     ${CMAKE_CURRENT_BINARY_DIR}/converter_roundtrip)
    set_tests_properties(neural_converter_roundtrip PROPERTIES LABELS neural TIMEOUT 120)
    # The training script's PyTorch VNNOccNet must stay the oracle's network (latent and occupancy within 1e-4).
    add_test(NAME neural_train_ndf_matches_oracle
             COMMAND ${NODTAMP_TORCH_PYTHON} ${PROJECT_SOURCE_DIR}/tools/train_ndf.py check-oracle
                     ${PROJECT_SOURCE_DIR}/tests/data/ndf/small_dense)
    set_tests_properties(neural_train_ndf_matches_oracle PROPERTIES LABELS neural TIMEOUT 120)
  else()
    message(STATUS "nodtamp: python3 cannot import torch; the NDF converter test is not registered")
  endif()
endif()

