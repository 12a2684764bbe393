; canopen.inc -- CiA 301 communication: frame dispatch, NMT slave, heartbeat, SDO server,
; SYNC consumer, RPDO1 / TPDO1 / TPDO2, EMCY.  Everything here runs in the main loop.
;
; A received frame arrives in FCOB / FDLC / FRTR / FD (mbx_link.inc); frames to send are
; built in TCOB / TDLC / TD and handed to SENDF.

; SENDF: the frame TCOB / TDLC / TD on every link the board serves
SENDF:          LDB     MA, LINKS
                JBC     MA, LK_ISA, SE1
                CALL    MBXSEND
SE1:            LDB     MA, LINKS
                JBC     MA, LK_CAN, SE2
                CALL    CANSEND
SE2:            LDB     MA, LINKS
                JBC     MA, LK_SER, SE3
                CALL    SERSEND
SE3:            RET

; SYNCCAP: the software latch of the counter at a SYNC's reception, for links without the
; hardware SYNC strobe (called by a link's interrupt handler: uses XT, XB)
SYNCCAP:        LD      XT, ENC_COUNT
                ST      XT, SWCAP
                LDB     XB, #1
                STB     XB, SWCAPF
                RET

; --- dispatch -----------------------------------------------------------------------------
DISPATCH:       CMPB    FRTR, #0
                JE      DP1
                BR      IGNORED                 ; remote frames are not used
DP1:            LD      MA, FCOB
                CMP     MA, #0
                JNE     DP2
                BR      NMTCMD
DP2:            LD      MB, COBSYNC
                AND     MB, #07FFH
                CMP     MA, MB
                JNE     DP3
                BR      SYNCFRAME
DP3:            LDB     MC, NMTST
                CMPB    MC, #NMT_STOPPED
                JNE     DP4
                RET                             ; stopped: only NMT
DP4:            LD      MB, RPDO1ID+2
                JBS     MB+1, 7, DP5            ; bit 31: RPDO1 not valid
                LD      MB, RPDO1ID
                AND     MB, #07FFH
                CMP     MA, MB
                JNE     DP5
                BR      RPDO
DP5:            LDBZE   MB, NODEID
                ADD     MB, #600H
                CMP     MA, MB
                JNE     DP9
                BR      SDO
DP9:            RET                             ; for another node or another service

IGNORED:        LD      PTR, #LNKIGN
                CALL    COUNT
                RET

; --- NMT ----------------------------------------------------------------------------------
NMTCMD:         CMPB    FDLC, #2
                JE      NM1
                BR      IGNORED
NM1:            LDB     MA, FD+1                ; addressed to us, or to all (0)?
                CMPB    MA, #0
                JE      NM2
                CMPB    MA, NODEID
                JE      NM2
                RET
NM2:            LDB     MA, FD
                LDB     MB, #NMT_OPER
                CMPB    MA, #01H
                JE      SETNMT
                LDB     MB, #NMT_STOPPED
                CMPB    MA, #02H
                JE      SETNMT
                LDB     MB, #NMT_PREOP
                CMPB    MA, #80H
                JE      SETNMT
                CMPB    MA, #81H
                JE      RESETNODE
                CMPB    MA, #82H
                JE      RESETCOMM
                RET                             ; not a command: ignored

; SETNMT: enter NMT state MB (a heartbeat tells the master at once)
SETNMT:         LDB     MA, NMTST
                CMPB    MA, MB
                JE      SN9
                STB     MB, NMTST
                CALL    UPDMON
                LD      MA, HBMS
                CMP     MA, #0
                JE      SN9
                CALL    SENDHB
SN9:            RET

RESETNODE:      LD      MA, #SIG_SAFE           ; an intended reset: not a warm-reset fault
                ST      MA, SIG
                RST

RESETCOMM:      CALL    COMDEFAULTS
                CALL    BOOTUP
                RET

; BOOTUP: the boot-up message, then pre-operational
BOOTUP:         LDB     MA, #NMT_BOOT
                STB     MA, NMTST
                CALL    SENDHB
                LDB     MA, #NMT_PREOP
                STB     MA, NMTST
                CALL    UPDMON
                RET

; --- heartbeat ----------------------------------------------------------------------------
SENDHB:         LDBZE   MA, NODEID
                ADD     TCOB, MA, #700H
                LDB     TD, NMTST
                LDB     TDLC, #1
                CALL    SENDF
                RET

; HBSCHED: the next heartbeat one period from now (0x1017 = 0: none)
HBSCHED:        LD      MA, HBTK
                LD      HBCNT, MA
                RET

; --- SYNC as a whole frame (the token is handled by the EXTINT handler) -------------------
SYNCFRAME:      LD      MA, ENC_COUNT           ; latched here, in software, unless the
                LDB     MB, FCAPF               ; link latched it at the frame's reception
                JBC     MB, 0, SYF1
                LD      MA, FCAP
SYF1:           ST      MA, SWCAP
                LDB     MA, #1
                STB     MA, SWCAPF
                PUSHF                           ; no link handler may run now (they call
                LDB     INT_MASK, #TICK_ONLY ; ARMSYNC too), but the tick may:
                EI                              ; ARMSYNC takes 100 states
                CALL    ARMSYNC
                POPF
                ORB     EVENTS, #(1 SHL EV_SYNC)
                RET

; ONSYNC: sample and send the synchronous TPDOs, then apply the armed controlword
ONSYNC:         LDB     MA, ENC_CAPST           ; the position at the SYNC instant: the
                JBC     MA, 0, OS1              ; hardware capture if there was one,
                LD      MB, ENC_CAP
                SJMP    OS3
OS1:            LDB     MA, SWCAPF              ; else the software latch of a SYNC frame,
                JBC     MA, 0, OS2
                CLRB    MA
                STB     MA, SWCAPF
                LD      MB, SWCAP
                SJMP    OS3
OS2:            LD      MB, ENC_COUNT           ; else now
OS3:            DI                              ; p + int16(capture - count_prev), with
                LD      MT2, P                  ; p and count_prev of the same tick
                LD      MT2+2, P+2
                LD      MC, CNTP
                EI
                SUB     MB, MC
                LD      MT1, MB
                EXT     MT1
                ADD     MT2, MT1
                ADDC    MT2+2, MT1+2            ; MT2 = position actual at the SYNC
                LDB     MA, NMTST
                CMPB    MA, #NMT_OPER
                JNE     OS8
                ; TPDO1: statusword, position actual
                CALL    MKSW
                LD      MA, SW
                LD      TD, MA
                LD      TD+2, MT2
                LD      TD+4, MT2+2
                LD      PTR, #TPDO1DESC
                CALL    TPDOSEND
                ; TPDO2: velocity actual, servo output
                CALL    VELACT
                LD      MA, VACT
                LD      TD, MA
                LD      MA, VACT+2
                LD      TD+2, MA
                LD      TD+4, UOUT
                LD      PTR, #TPDO2DESC
                CALL    TPDOSEND
OS8:            JBC     RFLAGS, RF_CWARM, OS9   ; the RPDO's controlword takes effect now
                ANDB    RFLAGS, #0FFH XOR (1 SHL RF_CWARM)
                LD      MA, ARMTV               ; (GOAL, its clamp, is the tick's)
                ST      MA, TGT
                LD      MA, ARMTV+2
                ST      MA, TGT+2
                LD      MA, ARMCW
                CALL    APPLYCW
OS9:            RET

; TPDOSEND: TD[0..5] as the TPDO described at [PTR] (COB-ID variable, transmission type,
; SYNC counter, last data sent), if it is valid and due at this SYNC
TPDOSEND:       LD      PTR2, [PTR]+            ; the COB-ID (a long)
                LD      MA, 2[PTR2]
                JBS     MA+1, 7, TS9            ; bit 31: not valid
                LD      MA, [PTR2]
                AND     MA, #07FFH
                LD      TCOB, MA
                LD      PTR2, [PTR]+            ; transmission type
                LDB     MB, [PTR2]
                LD      PTR2, [PTR]+            ; SYNC counter
                LD      MD, [PTR]               ; last data sent
                CMPB    MB, #0
                JNE     TS2
                CMP     TD, [MD]                ; type 0: only if the data changed
                JNE     TS4
                CMP     TD+2, 2[MD]
                JNE     TS4
                CMP     TD+4, 4[MD]
                JNE     TS4
TS9:            RET
TS2:            LDB     MC, [PTR2]              ; type n: every n-th SYNC
                INCB    MC
                STB     MC, [PTR2]
                CMPB    MC, MB
                JNC     TS9
                STB     ZERO_REG, [PTR2]
TS4:            ST      TD, [MD]
                ST      TD+2, 2[MD]
                ST      TD+4, 4[MD]
                LDB     TDLC, #6
                CALL    SENDF
                RET

                ORG     ($ + 1) AND 0FFFEH
TPDO1DESC:      DCW     TPDO1ID, TPDO1TT, TPDO1N, LASTT1
TPDO2DESC:      DCW     TPDO2ID, TPDO2TT, TPDO2N, LASTT2

; VELACT: velocity actual 0x606C = VBLK * f_s / VWIN: the mean over the last whole window
; of VWIN ticks, truncated toward zero
VELACT:         DI
                LD      MT1, VBLK
                LD      MT1+2, VBLK+2
                EI
                CLRB    MC                      ; MC = 1: negative
                JBC     MT1+3, 7, VA1
                LDB     MC, #1
                NOT     MT1
                NOT     MT1+2
                ADD     MT1, #1
                ADDC    MT1+2, ZERO_REG
VA1:            MULU    MT0, MT1, FS            ; |VBLK| * f_s (|VBLK| < 2^20: 32 bits hold it)
                MULU    MT2, MT1+2, FS
                ADD     MT0+2, MT2
                SHRL    MT0, #VWIN_SHIFT
                CMPB    MC, #0
                JE      VA2
                NOT     MT0
                NOT     MT0+2
                ADD     MT0, #1
                ADDC    MT0+2, ZERO_REG
VA2:            ST      MT0, VACT
                ST      MT0+2, VACT+2
                RET

; --- RPDO1: controlword, target velocity --------------------------------------------------
RPDO:           LDB     MA, NMTST
                CMPB    MA, #NMT_OPER
                JE      RP1
                RET                             ; PDOs only when operational
RP1:            CMPB    FDLC, #6
                JC      RP2
                BR      IGNORED                 ; too short: not used
RP2:            LD      MT0, FD+2               ; the target, clamped here for the tick
                LD      MT0+2, FD+4
                CALL    CLAMPVMAX
                LDB     MA, RPDO1TT
                CMPB    MA, #241
                JC      RP5                     ; 254, 255: asynchronous
                PUSHF                           ; synchronous: armed by the next SYNC (no
                LDB     INT_MASK, #TICK_ONLY ; link handler may run ARMSYNC now;
                EI                              ; the tick may: this takes 50 states)
                LD      PENDCW, FD
                ST      FD+2, PENDTV
                ST      FD+4, PENDTV+2
                LD      PENDGOAL, MT0
                LD      PENDGOAL+2, MT0+2
                ORB     RFLAGS, #(1 SHL RF_NEW)
                CLR     RAGE
                POPF
                RET
RP5:            ST      FD+2, TGT               ; asynchronous: at once
                ST      FD+4, TGT+2
                DI                              ; (GOAL is the tick's)
                LD      GOAL, MT0
                LD      GOAL+2, MT0+2
                CLR     RAGE
                EI
                LD      MA, FD
                CALL    APPLYCW
                RET

; --- EMCY ---------------------------------------------------------------------------------
; EMCYSEND: error code MA with the error register and the fault cause flags
EMCYSEND:       LDB     MB, NMTST
                CMPB    MB, #NMT_STOPPED
                JE      EM9
                LDBZE   MB, NODEID
                ADD     TCOB, MB, #80H
                LD      TD, MA
                LDB     TD+2, ERRREG
                LD      MB, FAULTS
                LDB     TD+3, MB
                LDB     TD+4, MB+1
                CLRB    TD+5
                CLR     TD+6
                LDB     TDLC, #8
                CALL    SENDF
EM9:            RET

; --- SDO server ---------------------------------------------------------------------------
SDO:            CMPB    FDLC, #8
                JE      SD1
                BR      IGNORED
SD1:            LDBZE   MB, NODEID
                ADD     TCOB, MB, #580H
                LDB     TDLC, #8
                LDB     MB, FD                  ; the command specifier: bits 7-5 (CiA 301:
                ANDB    MB, #0E0H               ; the request's other bits of an upload
                CMPB    MB, #20H                ; initiate or an abort are not used)
                JNE     SD2
                BR      SDODL                   ; download initiate
SD2:            CMPB    MB, #40H
                JNE     SD3
                BR      SDOUL                   ; upload initiate
SD3:            CMPB    MB, #60H
                JNE     SD4
                BR      SDOULS                  ; upload segment
SD4:            CMPB    MB, #80H                ; an abort (never answered)
                JNE     SD5
                LDB     MA, #0                  ; the client aborted: forget the transfer
                STB     MA, SDOST
                RET
SD5:            LD      MT2, #0001H             ; 0x05040001: command specifier not valid
                LD      MT2+2, #0504H
                BR      SDOABORT

; SDOABORT: abort code MT2 for the object in the request (FD+1..FD+3)
SDOABORT:       CLR     SDOTC
                LDBZE   MA, NODEID
                ADD     TCOB, MA, #580H
                LDB     TDLC, #8
                LDB     TD, #80H
                LDB     TD+1, FD+1
                LDB     TD+2, FD+2
                LDB     TD+3, FD+3
                LD      TD+4, MT2
                LD      TD+6, MT2+2
                LDB     MA, #0
                STB     MA, SDOST
                CALL    SENDF
                RET

; SDOREQ: MA = index, MB = subindex of the request; PTR = its entry, or MT2 = abort code
SDOREQ:         LDB     MA, FD+1
                LDB     MA+1, FD+2
                LDB     MB, FD+3
                CALL    ODFIND
                RET

; the response's first four bytes: command MC, the request's index and subindex
SDOHEAD:        LDBZE   MA, NODEID              ; (a hook may have sent a frame of its own)
                ADD     TCOB, MA, #580H
                LDB     TDLC, #8
                LDB     TD, MC
                LDB     TD+1, FD+1
                LDB     TD+2, FD+2
                LDB     TD+3, FD+3
                RET

SDOUL:          LDB     MA, #0                  ; a new request ends any transfer
                STB     MA, SDOST
                CALL    SDOREQ
                CMP     MT2, #0
                JNE     SU0
                CMP     MT2+2, #0
                JE      SU1
SU0:            BR      SDOABORT
SU1:            LDB     MA, 3[PTR]              ; attributes
                JBS     MA, OD_RBIT, SU2
                LD      MT2, #0001H             ; 0x06010001: write-only
                LD      MT2+2, #0601H
                BR      SDOABORT
SU2:            ANDB    MA, #07H
                JE      SUSTR
                CALL    ODREAD                  ; size 1, 2 or 4: expedited
                LDB     MA, 3[PTR]
                ANDB    MA, #07H
                LDB     MC, #4                  ; command 43H | (4 - size) << 2
                SUBB    MC, MA
                SHLB    MC, #2
                ORB     MC, #43H
                CALL    SDOHEAD
                LD      MA, TMPL
                LD      TD+4, MA
                LD      MA, TMPL+2
                LD      TD+6, MA
                CALL    SENDF
                RET
SUSTR:          LD      MC, 6[PTR]              ; a string: its length and address
                LD      MD, 4[PTR]
                CMP     MC, #5
                JC      SUSEG
                LDB     MA, #4                  ; up to 4 bytes: expedited
                SUBB    MA, MC
                SHLB    MA, #2
                ORB     MA, #43H
                LDB     MC, MA
                CALL    SDOHEAD
                CLR     TD+4
                CLR     TD+6
                LD      PTR2, #TD+4
                LD      MC, 6[PTR]
SS1:            CMP     MC, #0
                JE      SS2
                LDB     MA, [MD]+
                STB     MA, [PTR2]+
                DEC     MC
                SJMP    SS1
SS2:            CALL    SENDF
                RET
SUSEG:          ST      MD, SDOPTR              ; segmented: the size first
                ST      MC, SDOLEFT
                LDB     MA, FD+1
                LDB     MA+1, FD+2
                ST      MA, SDOIDX
                LDB     MA, FD+3
                STB     MA, SDOSUB
                LDB     MA, #1
                STB     MA, SDOST
                LDB     MA, #0
                STB     MA, SDOTGL
                CALL    SDORESTART
                LDB     MC, #41H
                CALL    SDOHEAD
                LD      MA, SDOLEFT
                LD      TD+4, MA
                CLR     TD+6
                CALL    SENDF
                RET

; SDORESTART: the segmented transfer times out 1 s from now
SDORESTART:     LD      MA, SDOTK
                LD      SDOTC, MA
                RET

SDOULS:         LDB     MB, SDOST
                CMPB    MB, #1
                JE      SG1
                BR      SD5                     ; no upload in progress
SG1:            LDB     MB, FD                  ; the toggle bit must alternate
                ANDB    MB, #10H
                CMPB    MB, SDOTGL
                JE      SG2
                LD      MT2, #0000H             ; 0x05030000: toggle bit not alternated
                LD      MT2+2, #0503H
                LD      MA, SDOIDX
                STB     MA, FD+1
                STB     MA+1, FD+2
                LDB     MA, SDOSUB
                STB     MA, FD+3
                BR      SDOABORT
SG2:            LD      MC, SDOLEFT             ; n = min(7, left) bytes
                CMP     MC, #8
                JNC     SG3
                LD      MC, #7
SG3:            CLR     TD
                CLR     TD+2
                CLR     TD+4
                CLR     TD+6
                LD      PTR2, #TD+1
                LD      MD, SDOPTR
                LD      MA, MC
SG4:            LDB     MB, [MD]+
                STB     MB, [PTR2]+
                DEC     MA
                JNE     SG4
                ST      MD, SDOPTR
                LD      MA, SDOLEFT
                SUB     MA, MC
                ST      MA, SDOLEFT
                LDB     MB, #7                  ; byte 0 = t << 4 | (7 - n) << 1 | c
                SUBB    MB, MC
                SHLB    MB, #1
                ORB     MB, SDOTGL
                CMP     MA, #0
                JNE     SG5
                ORB     MB, #1                  ; the last segment
                LDB     MA, #0
                STB     MA, SDOST
                CLR     SDOTC
SG5:            STB     MB, TD
                LDB     MA, SDOTGL
                XORB    MA, #10H
                STB     MA, SDOTGL
                CALL    SDORESTART
                CALL    SENDF
                RET

SDOTIMEOUT:     LDB     MA, SDOST               ; the client went silent: abort 0x05040000
                CMPB    MA, #0
                JE      SM9
                LD      MA, SDOIDX
                STB     MA, FD+1
                STB     MA+1, FD+2
                LDB     MA, SDOSUB
                STB     MA, FD+3
                LDBZE   MB, NODEID
                ADD     TCOB, MB, #580H
                LDB     TDLC, #8
                LD      MT2, #0000H
                LD      MT2+2, #0504H
                CALL    SDOABORT
SM9:            RET

SDODL:          LDB     MA, #0                  ; a new request ends any transfer
                STB     MA, SDOST
                CALL    SDOREQ
                CMP     MT2, #0
                JNE     SW0
                CMP     MT2+2, #0
                JE      SW1
SW0:            BR      SDOABORT
SW1:            LDB     MA, 3[PTR]
                JBS     MA, OD_WBIT, SW2
                LD      MT2, #0002H             ; 0x06010002: read-only
                LD      MT2+2, #0601H
                BR      SDOABORT
SW2:            LDB     MB, FD                  ; expedited?
                JBS     MB, 1, SW3
                BR      SD5                     ; segmented download: not supported
SW3:            ANDB    MA, #07H                ; MA = the object's size
                JBC     MB, 0, SW5              ; size indicated: 4 - n
                LDB     MC, MB
                SHRB    MC, #2
                ANDB    MC, #03H
                LDB     MD, #4
                SUBB    MD, MC
                CMPB    MD, MA
                JE      SW5
                LD      MT2, #0012H             ; 0x06070012: too long
                JH      SW4
                LD      MT2, #0013H             ; 0x06070013: too short
SW4:            LD      MT2+2, #0607H
                BR      SDOABORT
SW5:            LD      MC, FD+4                ; the value, as a long
                LD      MD, FD+6
                CMPB    MA, #4
                JE      SW7
                CLR     MD
                CMPB    MA, #2
                JE      SW6
                CLRB    MC+1
                LDB     MB, 3[PTR]              ; a signed byte: extend
                JBC     MB, OD_SBIT, SW7
                EXTB    MC
                SJMP    SW6A
SW6:            LDB     MB, 3[PTR]              ; a signed word: extend
                JBC     MB, OD_SBIT, SW7
SW6A:           LD      MT1, MC
                EXT     MT1
                LD      MD, MT1+2
SW7:            ST      MC, TMPL
                ST      MD, TMPL+2
                CALL    ODLIMITS
                CMP     MT2+2, #0
                JE      SW7A
                BR      SDOABORT
SW7A:
                LDB     MA, 8[PTR]              ; a write hook, or the plain write
                CMPB    MA, #0
                JNE     SW8
                CALL    ODWRITE
                SJMP    SW9
SW8:            LDBZE   MA, 8[PTR]
                SHL     MA, #1
                LD      MA, HOOKS-2[MA]
                PUSH    #SW8R                   ; CALL [MA]
                BR      [MA]
SW8R:           CMP     MT2+2, #0
                JE      SW9
                BR      SDOABORT
SW9:            LDB     MC, #60H
                CALL    SDOHEAD
                CLR     TD+4
                CLR     TD+6
                CALL    SENDF
                RET

; ODLIMITS: TMPL against the entry's limits; MT2 = 0 or the abort code
ODLIMITS:       CLR     MT2
                CLR     MT2+2
                LD      PTR2, 6[PTR]
                CMP     PTR2, #0
                JE      OL9
                LDB     MB, 3[PTR]
                LD      MC, TMPL                ; value - min
                LD      MD, TMPL+2
                SUB     MC, [PTR2]+
                SUBC    MD, [PTR2]+
                JBS     MB, OD_SBIT, OL1
                JNC     OL2                     ; unsigned: borrow = below the minimum
                SJMP    OL3
OL1:            JGE     OL3                     ; signed
OL2:            LD      MT2, #0032H             ; 0x06090032: value too low
                LD      MT2+2, #0609H
                RET
OL3:            LD      MC, [PTR2]+             ; max - value
                LD      MD, [PTR2]
                SUB     MC, TMPL
                SUBC    MD, TMPL+2
                JBS     MB, OD_SBIT, OL4
                JC      OL9
                SJMP    OL5
OL4:            JGE     OL9
OL5:            LD      MT2, #0031H             ; 0x06090031: value too high
                LD      MT2+2, #0609H
OL9:            RET

; ODFIND: the entry of index MA, subindex MB in PTR; MT2 = 0, or the abort code
ODFIND:         LD      PTR, #ODTAB
                CLRB    MC                      ; MC = 1 once the index was seen
OF1:            LD      MD, [PTR]
                CMP     MD, #0FFFFH
                JE      OF8
                CMP     MD, MA
                JNE     OF2
                LDB     MC, #1
                LDB     MD, 2[PTR]
                CMPB    MD, MB
                JNE     OF2
                CLR     MT2
                CLR     MT2+2
                RET
OF2:            ADD     PTR, #ODSIZE
                SJMP    OF1
OF8:            LD      MT2, #0000H             ; 0x06020000: no such object
                LD      MT2+2, #0602H
                CMPB    MC, #0
                JE      OF9
                LD      MT2, #0011H             ; 0x06090011: no such subindex
                LD      MT2+2, #0609H
OF9:            RET

; ODREAD: the entry's value into TMPL (4 bytes, zero above its size), atomically (the
; interrupts are off for one or two word moves only)
ODREAD:         LDB     MA, 9[PTR]              ; a read hook first
                CMPB    MA, #1
                JNE     ORD1
                CALL    VELACT
ORD1:           CMPB    MA, #2
                JNE     ORD1A
                CALL    MKSW
ORD1A:          CMPB    MA, #4
                JNE     ORD2
                DI                              ; 0x60F4 = r - p
                SUB     MT1, R, P
                LD      MT1+2, R+2
                SUBC    MT1+2, P+2
                EI
                ST      MT1, FEA
                ST      MT1+2, FEA+2
ORD2:           LD      MD, 4[PTR]
                LDB     MC, 3[PTR]
                ANDB    MC, #07H
                CLR     MT1
                CLR     MT1+2
                CMPB    MC, #1
                JNE     ORD3
                LDB     MT1, [MD]
                SJMP    ORD5
ORD3:           DI
                LD      MT1, [MD]
                CMPB    MC, #4
                JNE     ORD4
                LD      MT1+2, 2[MD]
ORD4:           EI
ORD5:           LDB     MA, 9[PTR]              ; read hook 3: TIMER1 ticks to states
                CMPB    MA, #3
                JNE     ORD6
                SHLL    MT1, #3
ORD6:           ST      MT1, TMPL
                ST      MT1+2, TMPL+2
                RET

; ODWRITE: TMPL into the entry's variable, atomically
ODWRITE:        LD      MD, 4[PTR]
                LDB     MC, 3[PTR]
                ANDB    MC, #07H
                LD      MT1, TMPL
                LD      MT1+2, TMPL+2
                CMPB    MC, #1
                JNE     OW1
                STB     MT1, [MD]
                RET
OW1:            DI
                ST      MT1, [MD]
                CMPB    MC, #4
                JNE     OW2
                ST      MT1+2, 2[MD]
OW2:            EI
                RET
