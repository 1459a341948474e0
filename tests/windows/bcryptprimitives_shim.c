/* TEST-ONLY stand-in for Windows' bcryptprimitives.dll, which wine 8.0 lacks: Rust's std (1.78+)
 * imports ProcessPrng from it; Windows 10 and newer have it. Copied beside the test masters
 * (never into an FMU) so that the win64 binaries load under wine. */
#include <windows.h>
#include <ntsecapi.h>

BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T size) {
    return RtlGenRandom(data, (ULONG)size);
}
