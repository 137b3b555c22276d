// Every compile-time switch of the renderer, declared with its default. render/program.py injects
// overrides right after #version; it refuses names not declared here (#ifndef NAME).
//
// HAS_*     what the encoded scene contains (from the encoder's capability metadata)
// VARIANT_* runtime options (--aa, shadows, curved mesh)
// CONFIG_*  sizes of fixed arrays and loop bounds

#ifndef HAS_DETAIL
#define HAS_DETAIL 0          // a grid + data texture is bound (0: base surface only)
#endif
#ifndef HAS_QUADRATIC
#define HAS_QUADRATIC 1       // some element is a quadratic Bezier
#endif
#ifndef HAS_CSG
#define HAS_CSG 1             // some cell lists several elements or a relation (Algorithm 3)
#endif
#ifndef HAS_PROTRUSION
#define HAS_PROTRUSION 1      // some profile rises above the base (h_top > 0)
#endif
#ifndef HAS_PERTURBATION
#define HAS_PERTURBATION 1    // some path has a perturbation
#endif
#ifndef HAS_CURVED_PERTURBATION
#define HAS_CURVED_PERTURBATION 1 // some perturbation bends along its path (a sine): probe perturbed hits
#endif
#ifndef HAS_CAPS
#define HAS_CAPS 1            // with HAS_CSG: some path end is capped (a cap element beyond an isolated end)
#endif
#ifndef HAS_CORNER
#define HAS_CORNER 1          // with HAS_CSG: some joint of two elements is a corner (the miter clip)
#endif
#ifndef HAS_INTERSECTED_END
#define HAS_INTERSECTED_END 1 // with HAS_CSG: some end stops on another path's centre line (a T-junction)
#endif
#ifndef VARIANT_AA
#define VARIANT_AA 0          // approximate antialiasing (section 5.7)
#endif
#ifndef VARIANT_FAR
#define VARIANT_FAR 0         // with VARIANT_AA: footprints wider than a cell read the far-view pyramid
#endif
#ifndef VARIANT_EMPTY
#define VARIANT_EMPTY 0       // the empty pass: only fragments whose rays meet no element (render/renderer.py)
#endif
#ifndef VARIANT_FAR_PASS
#define VARIANT_FAR_PASS 0    // with VARIANT_FAR: the far pass, only fragments the statistics alone shade
#endif
#ifndef VARIANT_SHADOWS
#define VARIANT_SHADOWS 1     // trace the visible point towards the light (section 5.6)
#endif
#ifndef VARIANT_CURVED
#define VARIANT_CURVED 0      // track the mesh curvature along the ray ([20])
#endif
#ifndef VARIANT_AOV
#define VARIANT_AOV 1         // write the hit, normal and texture-normal buffers (0: the colour alone)
#endif
#ifndef CONFIG_PROFILE_STAGE
#define CONFIG_PROFILE_STAGE 0 // bench --profile: stop after stage 1 walk, 2 cell decoding, 3 element
                               // frames, 4 the hit (intervals, CSG), 5 shadows; colour unshaded (0: all)
#endif
#ifndef CONFIG_FAR_STATS
#define CONFIG_FAR_STATS 0    // tests, with VARIANT_FAR: the footprint's statistics from the paths written in
                              // place of the colour and the AOVs (detail_filtered.glsl far_stats_hit)
#endif
#ifndef CONFIG_DATA_BUFFER
#define CONFIG_DATA_BUFFER 0  // from shader storage buffers (desktop GL; the renderer's choice): 1 the
                              // grid, 2 the grid and the data; 0 textures, as WebGL2 has no such buffers
#endif
#ifndef CONFIG_MAX_HITS
#define CONFIG_MAX_HITS 16    // most ray/profile intersections of one element (profile points + 1)
#endif
#ifndef CONFIG_MAX_LIST
#define CONFIG_MAX_LIST 16    // longest cell list
#endif
#ifndef CONFIG_AA_SAMPLES
#define CONFIG_AA_SAMPLES 4   // VARIANT_AA's supersamples where CSG is needed (offsets: u_aa_offsets)
#endif
#ifndef CONFIG_MAX_STEPS
#define CONFIG_MAX_STEPS 4096 // bound on the cells one ray walks (a safety net, never reached normally)
#endif
