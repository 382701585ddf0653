/* The words of a Gmsh file, read through a buffer, each with its line: the ASCII format is words
   separated by white space (any line ends: CRLF is fine), except a physical group's quoted name,
   which is the rest of its line. A second reader can open at a remembered word (a 4.1 node block
   lists its tags before their coordinates). */
#include "gmsh_file.h"
#include <ctype.h>

/* The next character, or EOF */
static int Get(GmshTokens *t)
{
  if (t->at == t->n) {
    t->offset += (long long)t->n;
    t->n  = fread(t->buf, 1, sizeof(t->buf), t->fp);
    t->at = 0;
    if (!t->n) return EOF;
  }
  return (unsigned char)t->buf[t->at++];
}

/* Open path at byte offset, whose line is line; *ok false when it cannot be opened (errno says why) */
PetscErrorCode GmshTokensOpen(GmshTokens *t, const char path[], long long offset, PetscInt line, PetscBool *ok)
{
  PetscFunctionBegin;
  t->fp     = fopen(path, "rb");
  t->n      = 0;
  t->at     = 0;
  t->offset = offset;
  t->line   = line;
  *ok       = (PetscBool)(t->fp && (!offset || !fseeko(t->fp, (off_t)offset, SEEK_SET)));
  PetscFunctionReturn(0);
}

/* The byte offset of the next character */
long long GmshTokensOffset(const GmshTokens *t)
{
  return t->offset + (long long)t->at;
}

/* The next word into t->tok (false at the end of the file); t->tokline is its line */
PetscBool GmshTokensNext(GmshTokens *t)
{
  int    c;
  size_t n = 0;

  while ((c = Get(t)) != EOF && isspace(c))
    if (c == '\n') t->line++;
  if (c == EOF) return PETSC_FALSE;
  t->tokline = t->line;
  t->toolong = PETSC_FALSE;
  for (; c != EOF && !isspace(c); c = Get(t)) {
    if (n + 1 < sizeof(t->tok)) t->tok[n++] = (char)c;
    else t->toolong = PETSC_TRUE;
  }
  t->tok[n] = 0;
  if (c == '\n') t->line++;
  return PETSC_TRUE;
}

/* The rest of the current line (its end eaten), without the white space around it */
void GmshTokensRestOfLine(GmshTokens *t, char buf[], size_t len)
{
  size_t n = 0;
  int    c;

  while ((c = Get(t)) != EOF && c != '\n')
    if (n + 1 < len && (n || !isspace(c))) buf[n++] = (char)c;
  if (c == '\n') t->line++;
  while (n && isspace((unsigned char)buf[n - 1])) n--;
  buf[n] = 0;
}

void GmshTokensClose(GmshTokens *t)
{
  if (t->fp) fclose(t->fp);
  t->fp = NULL;
}
