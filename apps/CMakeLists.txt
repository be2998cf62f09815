# Thin mains. `handcap` is the one program; each subcommand is a cmd_*.cpp.
file(GLOB HANDCAP_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/handcap/*.cpp)
add_executable(handcap ${HANDCAP_APP_SOURCES})
target_link_libraries(handcap PRIVATE handcap_sinks handcap_engine handcap_platform CLI11::CLI11 spdlog::spdlog handcap_options)
set_target_properties(handcap PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# The video plug-in is part of the program: built with it, installed beside it.
add_dependencies(handcap handcap_video)
install(TARGETS handcap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
