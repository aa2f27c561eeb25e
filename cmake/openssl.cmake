# Input fingerprints are SHA-256 digests; OpenSSL's libcrypto computes them (Debian: libssl-dev).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)   # OpenSSL::Crypto
