# Debian's KISS FFT is the shared float build only: without SHARED the config finds nothing.
find_package(kissfft CONFIG REQUIRED COMPONENTS SHARED float)  # kissfft::kissfft (Debian: libkissfft-dev)
