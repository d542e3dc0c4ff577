#pragma once
// Compiler settings shared by the core's headers and sources.

// HYBRIDREG_FLATTEN marks a hot function whose every call GCC should inline
// ([[gnu::flatten]]): at -O2 it leaves Eigen's small loops and the Jet
// arithmetic as calls. Under AddressSanitizer the attribute is dropped:
// instrumenting the fully inlined autodiff functor makes that one translation
// unit take about 40 minutes to compile.
#if defined(__SANITIZE_ADDRESS__)  // GCC
#define HYBRIDREG_FLATTEN
#elif defined(__has_feature)  // Clang
#if __has_feature(address_sanitizer)
#define HYBRIDREG_FLATTEN
#endif
#endif
#ifndef HYBRIDREG_FLATTEN
#define HYBRIDREG_FLATTEN [[gnu::flatten]]
#endif
