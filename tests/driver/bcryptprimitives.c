/*
 * Test-only stand-in for Windows' bcryptprimitives.dll, placed beside the win64 driver when it
 * runs under wine64 (Wine 8 lacks the DLL; every Windows 10 and later has it). Rust's standard
 * library imports ProcessPrng from it; this one answers from BCryptGenRandom. Never packed
 * into an FMU.
 * Build: x86_64-w64-mingw32-gcc -shared -o bcryptprimitives.dll bcryptprimitives.c -lbcrypt
 */
#include <windows.h>
#include <bcrypt.h>

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T size) {
    while (size > 0) {
        ULONG chunk = size > 0x40000000 ? 0x40000000 : (ULONG)size;
        if (BCryptGenRandom(NULL, data, chunk, BCRYPT_USE_SYSTEM_PREFERRED_RNG) != 0) {
            return FALSE;
        }
        data += chunk;
        size -= chunk;
    }
    return TRUE;
}
