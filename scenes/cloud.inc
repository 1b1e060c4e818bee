// cloud.inc -- the attractor as a cumulus cloud in a blue sky (POV-Ray 3.7).
//
// The density file (DataFile, a df3 spanning DensityMin .. DensityMax) fills
// a hollow, fully transparent unit box scaled onto that span, with two
// media in its interior (single scattering of sun and sky light, written
// out explicitly):
//   * extinction proportional to the density (a contrast curve on the
//     stored values gives the cloud a firmer, cauliflower edge);
//   * the light scattered towards the camera, proportional to the density
//     times the light that reaches each point: warm sunlight through the
//     cloud towards the sun, plus cool skylight.  The light reaching a point
//     is estimated by marching a few steps of the density towards the sun
//     and straight up, which gives the self-shadowing (bright sunlit top
//     and flank, grey underside).
// Scattering media lit by a light_source were measured at 2.1 s of tracing
// per 480 x 270 frame without media shadows and 6.7 s with them, against
// about 1 s here (scene.cloud_media: scattering selects them below).
// Nothing here is random (media jitter 0, no lights with jitter), so equal
// input gives equal pixels.
//
// A 3-D cloud (Dimension 3) is seen from a little below, looking up
// (CameraElevation), so that it stands above a hazy horizon, and its
// self-shadowing is marched stronger (CloudShadow).  With an orbiting camera
// (CameraOrbit, CameraAngle) the sun turns with the camera, so the lit flank
// stays on the same side of the picture.
//
// Needs from the frame file: BoundsMin, BoundsMax, DensityMin, DensityMax,
// DataFile; Dimension, CameraOrbit and CameraAngle are used if present.
//
// Options (declare before the include to override): CloudScattering (use real
// scattering media instead, see below), CloudMargin (0.08),
// CloudSamples (5), CloudOpacity, CloudShadow, CloudBase, CloudSun,
// CloudSky, CloudSunDir, CloudEdgeLo, CloudEdgeHi (see "settings"),
// CameraElevation (-7: a 3-D cloud's camera looks up 7 degrees).
//
// Recommended flags: +FN -D -GA +Q9 +A0.3 +AM1 +R2 -J +WT1 +L<scenes dir>

#version 3.7;
#include "common.inc"

global_settings {
  assumed_gamma 1.0
  max_trace_level 5
  adc_bailout 0.004
  ambient_light rgb 1
}

#ifndef (CloudMargin) #declare CloudMargin = 0.08; #end
// A 3-D cloud (or an orbiting camera) is seen from a little below, looking
// up, so that the cloud stands above the horizon (see "sky").
#ifndef (CameraElevation) #declare CameraElevation = -7; #end
IFS_Camera(CloudMargin)

#ifndef (DensityMin) #declare DensityMin = IFS_Lo; #end
#ifndef (DensityMax) #declare DensityMax = IFS_Hi; #end

// ------------------------------------------------------------ settings ---
#ifndef (CloudSamples)  #declare CloudSamples = 5;  #end   // media samples per ray (method 3, one subdivision)
#ifndef (CloudOpacity)  #declare CloudOpacity = 6;  #end   // optical depth across the thinnest side, full density
// strength of the self-shadowing (1 = physical); a 3-D cloud's density is a
// sparser fog of points than a 2-D cloud's swelled columns, so its shadows are
// marched stronger to read as solid.
#ifndef (CloudShadow)
  #if (IFS_Solid) #declare CloudShadow = 3.5; #else #declare CloudShadow = 0.9; #end
#end
#ifndef (CloudBase)     #declare CloudBase = 0.7;   #end   // darkening of the underside by cloud above (0..1)
#ifndef (CloudSun)      #declare CloudSun = 1.0;    #end   // sunlight brightness
#ifndef (CloudSky)      #declare CloudSky = 1.0;    #end   // skylight brightness

// Direction towards the sun: low (about 30 degrees up), from the upper left
// and a touch behind the cloud, so the sunlit top and left flank are bright
// and the side facing the camera shades down to a grey base.
#ifndef (CloudSunDir) #declare CloudSunDir = <-0.85, 0.50, 0.10>; #end
// The sun keeps its place relative to an orbiting camera (IFS_Turned), so the
// lit flank always faces the same way on screen.
#declare Cl_SunDir = vnormalize(IFS_Turned(CloudSunDir));

#declare Cl_SunColor = <1.00, 0.77, 0.52> * 0.86 * CloudSun;        // warm
#declare Cl_SkyColor = <0.30, 0.38, 0.56> * 0.60 * CloudSky;          // cool grey-blue

// ----------------------------------------------------------------- sky ---
#if (IFS_Solid)
// A 3-D cloud, seen from below, stands above a hazy horizon: the sky as
// below, then a far landscape under the horizon, fading into the haze
// (directions only, so it costs nothing and looks the same at every turn).
sky_sphere {
  pigment {
    function { min(max(0.5 + y * 1.3, 0), 1) }
    color_map {
      [0.000 rgb IFS_Lin(<0.20, 0.26, 0.22>)]
      [0.380 rgb IFS_Lin(<0.30, 0.37, 0.33>)]
      [0.470 rgb IFS_Lin(<0.45, 0.53, 0.53>)]
      [0.496 rgb IFS_Lin(<0.62, 0.69, 0.74>)]
      [0.500 rgb IFS_Lin(<0.70, 0.78, 0.88>)]
      [0.620 rgb IFS_Lin(<0.52, 0.67, 0.87>)]
      [0.800 rgb IFS_Lin(<0.32, 0.51, 0.81>)]
      [1.000 rgb IFS_Lin(<0.20, 0.39, 0.74>)]
    }
  }
}
#else
sky_sphere {
  pigment {
    // The camera sees about 15 degrees above and below the horizontal, so
    // the gradient is compressed into that band: pale near the horizon,
    // clear blue at the top of the frame.
    function { min(max(0.22 + y * 2.6, 0), 1) }
    color_map {
      [0.00 rgb IFS_Lin(<0.66, 0.76, 0.88>)]
      [0.35 rgb IFS_Lin(<0.47, 0.64, 0.87>)]
      [0.70 rgb IFS_Lin(<0.30, 0.50, 0.81>)]
      [1.00 rgb IFS_Lin(<0.20, 0.39, 0.74>)]
    }
  }
}
#end

// --------------------------------------------------------------- cloud ---
#declare Cl_Size = DensityMax - DensityMin;
#declare Cl_Size = <max(abs(Cl_Size.x), 1e-6), max(abs(Cl_Size.y), 1e-6), max(abs(Cl_Size.z), 1e-6)>;
#declare Cl_Lo = <min(DensityMin.x, DensityMax.x), min(DensityMin.y, DensityMax.y), min(DensityMin.z, DensityMax.z)>;
#declare Cl_Thick = min(Cl_Size.x, Cl_Size.y, Cl_Size.z);
#declare Cl_Sigma = CloudOpacity / Cl_Thick;         // extinction per unit length at full density

// Contrast curve on the stored density: gives the cloud a firmer,
// cauliflower edge instead of a blurry fringe.
#ifndef (CloudEdgeLo) #declare CloudEdgeLo = 0.08; #end
#ifndef (CloudEdgeHi) #declare CloudEdgeHi = 0.35; #end
#declare Cl_Density = density {
  density_file df3 DataFile interpolate 1
  color_map { [0 rgb 0] [CloudEdgeLo rgb 0] [CloudEdgeHi rgb 1] [1 rgb 1] }
}

// The stored density as a function of the box's unit coordinates (0 outside).
#declare Cl_Fd = function { pattern { density_file df3 DataFile interpolate 1 } }

// Sun direction in unit-box coordinates (one world unit = 1 / Cl_Size).
#declare Cl_Ux = Cl_SunDir.x / Cl_Size.x;
#declare Cl_Uy = Cl_SunDir.y / Cl_Size.y;
#declare Cl_Uz = Cl_SunDir.z / Cl_Size.z;

// Light reaching a point, as a transmittance 0..1.  The optical depth
// towards the sun is estimated from four steps of growing length (the i-th
// sample stands for the segment of length Wi around Ti).  Two steps
// straight up dim the result by up to CloudBase where there is cloud
// overhead: the sky and the light scattered down from the sunlit top reach
// the underside less, so the base is greyer.  Skipped (0) where there is
// no cloud.
#declare Cl_T1 = 0.05 * Cl_Thick;  #declare Cl_W1 = 0.09 * Cl_Thick;
#declare Cl_T2 = 0.15 * Cl_Thick;  #declare Cl_W2 = 0.13 * Cl_Thick;
#declare Cl_T3 = 0.33 * Cl_Thick;  #declare Cl_W3 = 0.24 * Cl_Thick;
#declare Cl_T4 = 0.68 * Cl_Thick;  #declare Cl_W4 = 0.46 * Cl_Thick;
#declare Cl_V1 = 0.18 * Cl_Thick / Cl_Size.y;
#declare Cl_V2 = 0.50 * Cl_Thick / Cl_Size.y;
#declare Cl_Ks = CloudShadow * Cl_Sigma;
#declare Cl_Sunlit = function(x, y, z) {
  select(Cl_Fd(x, y, z) - CloudEdgeLo, 0,
    exp(-Cl_Ks * (
        Cl_W1 * Cl_Fd(x + Cl_T1 * Cl_Ux, y + Cl_T1 * Cl_Uy, z + Cl_T1 * Cl_Uz)
      + Cl_W2 * Cl_Fd(x + Cl_T2 * Cl_Ux, y + Cl_T2 * Cl_Uy, z + Cl_T2 * Cl_Uz)
      + Cl_W3 * Cl_Fd(x + Cl_T3 * Cl_Ux, y + Cl_T3 * Cl_Uy, z + Cl_T3 * Cl_Uz)
      + Cl_W4 * Cl_Fd(x + Cl_T4 * Cl_Ux, y + Cl_T4 * Cl_Uy, z + Cl_T4 * Cl_Uz)))
    * (1 - CloudBase * 0.5 * (min(Cl_Fd(x, y + Cl_V1, z), 1) + min(Cl_Fd(x, y + Cl_V2, z), 1))))
}

// Light emitted (scattered towards the camera) per unit density, as a
// function of the sun transmittance L: sunlight L * Sun, plus skylight
// that is also dimmed deep inside / under the cloud, Sky * (0.35 + 0.65 L^0.35).
#macro Cl_Light(L)
  (Cl_SunColor * L + Cl_SkyColor * (0.35 + 0.65 * pow(L, 0.35)))
#end
#declare Cl_LightMap = color_map {
  [0.000 rgb Cl_Light(0.000)]
  [0.010 rgb Cl_Light(0.010)]
  [0.030 rgb Cl_Light(0.030)]
  [0.080 rgb Cl_Light(0.080)]
  [0.180 rgb Cl_Light(0.180)]
  [0.350 rgb Cl_Light(0.350)]
  [0.600 rgb Cl_Light(0.600)]
  [1.000 rgb Cl_Light(1.000)]
}

#declare Cl_Centre = Cl_Lo + 0.5 * Cl_Size;

#ifdef (CloudScattering)
// Physically lit alternative (scene.cloud_media: scattering): isotropic scattering media
// lit by a parallel sun that the media itself attenuates (self-shadowing), plus a dim sky
// fill from above, and a glow for the light scattered many times.  About three times
// slower; nothing in it is random either.
light_source {
  Cl_Centre + Cl_SunDir * 100 * vlength(Cl_Size)
  color rgb Cl_SunColor * 2.2
  parallel point_at Cl_Centre
  media_interaction on
  media_attenuation on
}
light_source {
  Cl_Centre + y * 100 * vlength(Cl_Size)
  color rgb Cl_SkyColor * 1.6
  parallel point_at Cl_Centre
  media_interaction on
  media_attenuation on
}
box {
  0, 1
  hollow
  texture { pigment { rgbt 1 } }
  interior {
    media {
      method 3
      intervals 1
      samples CloudSamples + 2, CloudSamples + 2
      aa_level 1
      aa_threshold 0.2
      jitter 0
      scattering { 1, rgb Cl_Sigma * 0.55 extinction 1 }
      // Light scattered many times inside a cloud brightens its shadowed body; single
      // scattering alone leaves it far too dark, so a soft skylit glow stands in for it.
      emission rgb Cl_Sigma * 0.55 * (Cl_SkyColor * 0.75 + Cl_SunColor * 0.1)
      density { Cl_Density }
    }
  }
  scale Cl_Size
  translate Cl_Lo
}
#else
box {
  0, 1
  hollow
  texture { pigment { rgbt 1 } }
  interior {
    // extinction
    media {
      method 3
      intervals 1
      samples CloudSamples, CloudSamples
      aa_level 1
      aa_threshold 0.2
      jitter 0
      absorption rgb Cl_Sigma
      density { Cl_Density }
    }
    // light scattered towards the camera: density x light(L)
    media {
      method 3
      intervals 1
      samples CloudSamples, CloudSamples
      aa_level 1
      aa_threshold 0.2
      jitter 0
      emission rgb Cl_Sigma
      density { Cl_Density }
      density { function { Cl_Sunlit(x, y, z) } color_map { Cl_LightMap } }
    }
  }
  scale Cl_Size
  translate Cl_Lo
}
#end
