# Result sinks: where tracked frames go (the engine's ResultSink,
# engine/tracker/result_sink.hpp) - the pose CSV and overlay video
# (result_writer), JSON lines over UDP (udp_sink) and to an MQTT broker
# (mqtt_sink). Above the engine: the engine never links or includes this.
file(GLOB HANDCAP_SINKS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(handcap_sinks STATIC ${HANDCAP_SINKS_SOURCES})
target_include_directories(handcap_sinks PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_sinks
  PUBLIC handcap_engine handcap_platform opencv_core opencv_imgproc
  PRIVATE handcap_options PkgConfig::MOSQUITTO spdlog::spdlog)
