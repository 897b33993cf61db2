# docs/deploy (the compose file, the Kubernetes manifests, the Dockerfile's
# runtime-packages.sh) against a real evod, on Debian's python3 with PyYAML.
if(EXISTS /usr/bin/python3 AND EVO_BUILD_CLIENT)
  add_test(NAME deploy_test
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy_test.py
            ${PROJECT_SOURCE_DIR} $<TARGET_FILE:evod> $<TARGET_FILE:evo>
            ${EVO_TEST_POSTGRES_DIR})
  set_tests_properties(deploy_test PROPERTIES TIMEOUT 300
    FIXTURES_REQUIRED postgres)
endif()
