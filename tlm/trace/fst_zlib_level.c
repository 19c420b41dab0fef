/* zlib level cap for GTKWave's FST writer (cmake/RtlmFst.cmake builds fstapi.c with
 * -Dcompress2=rtlm_fst_compress2, so its compress2() calls land here).
 *
 * fstapi.c packs each block's time table and the signal geometry with zlib level 9. On our
 * traces that one call was most of the writer's time: replaying a tre-benchmark `at` frame
 * (7.65 M stamps and changes) took 3.4 s at level 9 and 0.9-1.5 s at level 6, for a file 4 %
 * larger (docs/performance.md, "Trace formats"). GTKWave's own comment on its value chains
 * ("was 9...which caused performance drag") made the same trade there, at level 4. Levels up
 * to 6 pass unchanged; the output stays deterministic and any FST reader reads it (the level is not
 * recorded in the file). */
#undef compress2
#include <zlib.h>

int rtlm_fst_compress2(Bytef* dest, uLongf* destLen, const Bytef* source, uLong sourceLen,
                       int level);

int rtlm_fst_compress2(Bytef* dest, uLongf* destLen, const Bytef* source, uLong sourceLen,
                       int level) {
  return compress2(dest, destLen, source, sourceLen, level > 6 ? 6 : level);
}
