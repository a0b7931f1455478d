# navservo's one build description: the C library libnavservo (static and shared, no Python), its
# examples, its install (headers, libraries, pkg-config and CMake package files), and, when
# scikit-build-core drives it (pip install), the Python extension navservo._ext over the same sources.
#
#   cmake -S . -B build && cmake --build build          # build/libnavservo.{a,so}, build/servo_example, ...
#   cmake --install build --prefix P                     # P/include/navservo/, P/lib/, P/lib/pkgconfig/navservo.pc
cmake_minimum_required(VERSION 3.18)

# The version is stated once, in the public header (NAVSERVO_VERSION_*); pyproject.toml reads it too.
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/runtime/c/servo.h" _servo_h)
foreach(part MAJOR MINOR PATCH)
    string(REGEX MATCH "#define NAVSERVO_VERSION_${part} ([0-9]+)" _ "${_servo_h}")
    set(_version_${part} "${CMAKE_MATCH_1}")
endforeach()
project(navservo VERSION ${_version_MAJOR}.${_version_MINOR}.${_version_PATCH} LANGUAGES C)

include(GNUInstallDirs)
include(CheckIPOSupported)

option(NAVSERVO_EXAMPLES "Build the example programs of examples/" ON)
option(NAVSERVO_LIBRARIES "Build libnavservo (static and shared)" ON)

# The library's sources: what the derivation generated and the hand-written runtime.  This list is
# the only one; the Python extension adds runtime/c/ext.c to it.
set(NAVSERVO_SOURCES
    generated/navservo_generated.c generated/navservo_batch.c generated/navservo_module.c
    runtime/c/call.c runtime/c/mat3.c runtime/c/pose.c runtime/c/metric.c runtime/c/verdict.c runtime/c/hold.c
    runtime/c/rules.c runtime/c/integrate.c runtime/c/record.c runtime/c/plants.c runtime/c/simulate.c
    runtime/c/across.c runtime/c/laws.c runtime/c/estimators.c runtime/c/servo.c runtime/c/polygon.c runtime/c/camera_loop.c
    runtime/c/se3.c runtime/c/se3_loop.c runtime/c/se3_servo.c)
# The public headers: servo.h (the manual) and what it includes.
set(NAVSERVO_HEADERS
    runtime/c/servo.h runtime/c/nav.h
    generated/navservo_generated.h generated/navservo_batch.h generated/navservo_enums.h)

# Strict IEEE arithmetic, no FMA contraction: every build computes the same bits.  No errno and no
# trapping math change no value; they let the batch kernels' selects and sqrt vectorise.
set(NAVSERVO_C_OPTIONS $<IF:$<CONFIG:Debug>,-O0,-O2> -fno-fast-math -ffp-contract=off -fno-math-errno
    -fno-trapping-math)
if(CMAKE_C_COMPILER_ID MATCHES "GNU")
    list(APPEND NAVSERVO_C_OPTIONS -fno-semantic-interposition)
endif()

function(navservo_target target)
    target_include_directories(${target} PRIVATE generated runtime/c)
    target_compile_features(${target} PRIVATE c_std_11)
    target_compile_options(${target} PRIVATE ${NAVSERVO_C_OPTIONS})
    if(UNIX)
        target_link_libraries(${target} PRIVATE m)
    endif()
endfunction()

if(NAVSERVO_LIBRARIES)
    add_library(navservo_objects OBJECT ${NAVSERVO_SOURCES})
    navservo_target(navservo_objects)
    set_target_properties(navservo_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)

    add_library(navservo_static STATIC $<TARGET_OBJECTS:navservo_objects>)
    add_library(navservo_shared SHARED $<TARGET_OBJECTS:navservo_objects>)
    foreach(lib navservo_static navservo_shared)
        string(REPLACE "navservo_" "" kind ${lib})
        set_target_properties(${lib} PROPERTIES OUTPUT_NAME navservo EXPORT_NAME ${kind})
        target_include_directories(${lib} PUBLIC
            $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/runtime/c>
            $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/generated>
            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/navservo>)
        if(UNIX)
            target_link_libraries(${lib} PUBLIC m)
        endif()
    endforeach()
    set_target_properties(navservo_shared PROPERTIES
        VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
    add_library(navservo::static ALIAS navservo_static)
    add_library(navservo::shared ALIAS navservo_shared)

    install(TARGETS navservo_static navservo_shared EXPORT navservoTargets COMPONENT c
            ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
            LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
            RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
    install(FILES ${NAVSERVO_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/navservo COMPONENT c)
    install(EXPORT navservoTargets NAMESPACE navservo:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/navservo
            FILE navservoConfig.cmake COMPONENT c)
    include(CMakePackageConfigHelpers)
    write_basic_package_version_file(navservoConfigVersion.cmake COMPATIBILITY SameMajorVersion)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/navservoConfigVersion.cmake
            DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/navservo COMPONENT c)
    # navservo.pc finds its prefix from where it lies, so `cmake --install --prefix P` may choose any P.
    file(RELATIVE_PATH NAVSERVO_PC_PREFIX "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
    string(REGEX REPLACE "/$" "" NAVSERVO_PC_PREFIX "${NAVSERVO_PC_PREFIX}")
    configure_file(runtime/c/navservo.pc.in navservo.pc @ONLY)
    install(FILES ${CMAKE_CURRENT_BINARY_DIR}/navservo.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT c)

    if(NAVSERVO_EXAMPLES)
        file(GLOB NAVSERVO_EXAMPLE_SOURCES CONFIGURE_DEPENDS examples/*.c)
        foreach(source ${NAVSERVO_EXAMPLE_SOURCES})
            get_filename_component(name ${source} NAME_WE)
            add_executable(${name} ${source})
            target_compile_options(${name} PRIVATE ${NAVSERVO_C_OPTIONS})
            target_link_libraries(${name} PRIVATE navservo_static)
            set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
        endforeach()
    endif()
endif()

# The Python extension (pip install: scikit-build-core sets SKBUILD): the same sources with ext.c,
# compiled into one module with link-time optimisation.
if(SKBUILD)
    # runtime/ is copied into the wheel as it is (pyproject.toml's force-include), after this build's
    # install: an extension left there by another build (setuptools built in place) would replace this one.
    file(GLOB NAVSERVO_STALE "${CMAKE_CURRENT_SOURCE_DIR}/runtime/_ext*")
    list(FILTER NAVSERVO_STALE EXCLUDE REGEX "\\.pyi$")
    if(NAVSERVO_STALE)
        message(FATAL_ERROR "navservo: remove ${NAVSERVO_STALE}: a build output left in the source tree would "
                            "replace the extension this build makes (rm runtime/_ext*.so, then install again)")
    endif()
    find_package(Python REQUIRED COMPONENTS Interpreter Development.Module)
    Python_add_library(_ext MODULE WITH_SOABI runtime/c/ext.c ${NAVSERVO_SOURCES})
    navservo_target(_ext)
    check_ipo_supported(RESULT _ipo OUTPUT _ipo_why LANGUAGES C)
    if(_ipo)
        set_target_properties(_ext PROPERTIES INTERPROCEDURAL_OPTIMIZATION ON)
    endif()
    install(TARGETS _ext LIBRARY DESTINATION navservo COMPONENT python)
endif()
