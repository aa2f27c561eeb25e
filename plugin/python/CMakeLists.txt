# The Python binding is one module, installed with the library directory of the install prefix
# written into it (_INSTALL_LIBDIR), so that it finds the installed library wherever it is put;
# beside it its submodules (urbandict.distributed).
# The prefix is the one given at install time (cmake --install --prefix), hence install(CODE).
set(URBANDICT_INSTALL_PYTHONDIR "lib/python3/dist-packages" CACHE STRING
    "Where cmake --install puts the Python binding, relative to the prefix")
install(CODE "
  set(module_dir \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${URBANDICT_INSTALL_PYTHONDIR}\")
  file(READ \"${CMAKE_CURRENT_SOURCE_DIR}/urbandict.py\" text)
  string(REPLACE \"_INSTALL_LIBDIR = None\" \"_INSTALL_LIBDIR = '\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}'\" text \"\${text}\")
  file(MAKE_DIRECTORY \"\${module_dir}\")
  message(STATUS \"Installing: \${module_dir}/urbandict.py\")
  file(WRITE \"\${module_dir}/urbandict.py\" \"\${text}\")
  file(INSTALL \"${CMAKE_CURRENT_SOURCE_DIR}/urbandict_submodules\" DESTINATION \"\${module_dir}\" FILES_MATCHING PATTERN \"*.py\")
" COMPONENT python)
